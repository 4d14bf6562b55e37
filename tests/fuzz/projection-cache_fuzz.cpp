// libFuzzer target for projection caches: the fuzzed bytes are a CACHE.safetensors opened as
// `interp match` and the workbench open one. Whatever the bytes, opening must succeed or throw
// interp::Error, and an opened cache must answer for every row and top-k slot it claims to have
// (AddressSanitizer reports a read past the file).
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "fuzz-files.h"
#include "interp/projection-cache.h"
#include "src/core/error.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    const std::filesystem::path path = fuzz::temp_dir() / "cache.safetensors";
    fuzz::write_file(path, data, size);
    try {
        interp::ProjectionCache cache(path.string());
        volatile float sink = 0;
        std::vector<float> sem(cache.has_sem() ? std::stoul(cache.metadata().at("d_model")) : 0);
        for (int64_t r = 0; r < cache.rows(); ++r) {
            for (int64_t j = 0; j < cache.k(); ++j) sink = sink + float(cache.topk_id(r, j)) + cache.topk_prob(r, j);
            sink = sink + cache.lse(r) + cache.sem_norm(r);
            if (cache.has_sem()) cache.sem_row(r, sem.data());
        }
        (void)cache.mixture();
        (void)cache.identity();
    } catch (const interp::Error&) {
    }
    return 0;
}
