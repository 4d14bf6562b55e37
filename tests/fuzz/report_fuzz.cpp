// libFuzzer target for the whole of `interp report --eval`: an evaluation file read by
// steer::eval_read, then a report of the fixture's candidates written with its steering section
// (reports/report.h: tables, PLplot figures, the HTML page). Any input must give a report or
// throw interp::Error, within run.sh's time limit (-timeout): a figure that makes PLplot spin
// fails this target as a crash does.
#include <cstddef>
#include <cstdint>

#include "fuzz-files.h"
#include "interp/neuron-set.h"
#include "reports/report.h"
#include "src/core/error.h"
#include "src/steer/eval-read.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    static const interp::Candidates candidates = interp::candidates_read(INTERP_FUZZ_FIXTURES "/candidates.json");
    const std::filesystem::path path = fuzz::temp_dir() / "eval.json", out = fuzz::temp_dir() / "report";
    fuzz::write_file(path, data, size);
    try {
        interp::reports::report_write(out.string(), candidates, "candidates.json", {interp::steer::eval_read(path.string())});
        if (!std::filesystem::exists(out / "index.html")) __builtin_trap();
    } catch (const interp::Error&) {
    }
    return 0;
}
