// libFuzzer target for evaluation results (interp.eval/1) as `interp report --eval` reads them:
// the file is read by steer::eval_read (steer/eval-read.h) and given to steering_sections
// (reports/steering.h), which draws its figures; what it records of how it was run is read as
// `interp reproduce` reads it (steer::eval_info). Any input must give a section or throw
// interp::Error, within run.sh's time limit; another exception, a crash or a hang is a bug.
#include <cstddef>
#include <cstdint>

#include "fuzz-files.h"
#include "reports/steering.h"
#include "src/core/error.h"
#include "src/steer/eval-read.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    static const std::filesystem::path figures = [] {
        auto d = fuzz::temp_dir() / "report";
        std::filesystem::create_directories(d);
        return d;
    }();
    const std::filesystem::path path = fuzz::temp_dir() / "eval.json";
    fuzz::write_file(path, data, size);
    try {
        const interp::steer::EvalFile file = interp::steer::eval_read(path.string());
        try {
            interp::steer::eval_info(file);
        } catch (const interp::Error&) {
        }
        const auto sections = interp::reports::steering_sections({file}, figures.string(), "steering-0");
        if (sections.empty()) __builtin_trap();  // a file has at least one episode
        for (const auto& s : sections)
            if (s.figures.size() != s.captions.size()) __builtin_trap();
    } catch (const interp::Error&) {
    }
    return 0;
}
