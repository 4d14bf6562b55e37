// libFuzzer target for decisions files (interp/neuron-set.h, decisions_read): the fuzzed bytes are a
// file given to `interp filter --decisions`. Any input must load or throw interp::Error; a loaded
// list decides each neuron once.
#include <cstddef>
#include <cstdint>
#include <set>
#include <utility>

#include "fuzz-files.h"
#include "interp/neuron-set.h"
#include "src/core/error.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    const std::filesystem::path path = fuzz::temp_dir() / "decisions.json";
    fuzz::write_file(path, data, size);
    try {
        std::set<std::pair<int64_t, int64_t>> seen;
        for (const auto& d : interp::decisions_read(path.string()))
            if (!seen.emplace(d.layer, d.index).second) __builtin_trap();
    } catch (const interp::Error&) {
    }
    return 0;
}
