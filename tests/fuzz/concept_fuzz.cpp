// libFuzzer target for concept files (interp.concept/1, interp/concepts.h): the fuzzed bytes are a
// file given to `interp match --concept-file`. Any input must load or throw interp::Error; a loaded
// concept has a name and at least one non-empty word.
#include <cstddef>
#include <cstdint>

#include "fuzz-files.h"
#include "interp/concepts.h"
#include "src/core/error.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    const std::filesystem::path path = fuzz::temp_dir() / "concept.json";
    fuzz::write_file(path, data, size);
    try {
        const interp::Concept c = interp::concept_load(path.string());
        if (c.words.empty()) __builtin_trap();
        for (const auto& w : c.words)
            if (w.empty()) __builtin_trap();
    } catch (const interp::Error&) {
    }
    return 0;
}
