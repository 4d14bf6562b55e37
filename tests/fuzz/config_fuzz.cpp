// libFuzzer target for config.json: the fuzzed bytes are a model folder's config.json beside the
// weights of a tiny checkpoint (tiny-model.h), opened as `interp inspect` opens it. Any input must
// load or throw interp::Error; another exception or a crash is a bug.
#include <cstddef>
#include <cstdint>

#include "fuzz-files.h"
#include "model-load.h"
#include "src/core/error.h"
#include "tiny-model.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    static const std::filesystem::path dir = [] {
        auto d = fuzz::temp_dir() / "model";
        fuzz::write_tiny_weights(d);
        return d;
    }();
    fuzz::open_with_file(dir, "config.json", data, size);
    return 0;
}
