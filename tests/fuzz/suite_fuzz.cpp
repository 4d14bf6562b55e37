// libFuzzer target for suite files (interp.suite/1, src/sim/suite.h): the fuzzed bytes are a file
// given to `interp sim --suite-file`. Scenes resolve to the shipped ones (src/sim/assets). Any input
// must load or throw interp::Error; a loaded suite must find each of its tasks by name.
#include <cstddef>
#include <cstdint>

#include "fuzz-files.h"
#include "src/core/error.h"
#include "src/sim/suite.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    const std::filesystem::path path = fuzz::temp_dir() / "suite.json";
    fuzz::write_file(path, data, size);
    try {
        const interp::sim::Suite suite = interp::sim::Suite::load(path.string());
        for (size_t i = 0; i < suite.tasks.size(); ++i)
            if (suite.task_index(suite.tasks[i].name) != static_cast<int>(i)) __builtin_trap();
    } catch (const interp::Error&) {
    }
    return 0;
}
