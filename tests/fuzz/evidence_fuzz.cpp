// libFuzzer target for activation evidence (interp.evidence/1) as `interp report --evidence`
// reads it (steer/evidence-read.h). Any input must read or throw interp::Error; another
// exception, a crash or a hang is a bug, and so is a file read whose top steps or activations
// point outside its episodes.
#include <cstddef>
#include <cstdint>

#include "fuzz-files.h"
#include "src/core/error.h"
#include "src/steer/evidence-read.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    const std::filesystem::path path = fuzz::temp_dir() / "evidence.json";
    fuzz::write_file(path, data, size);
    try {
        const interp::steer::Evidence e = interp::steer::evidence_read(path.string());
        for (const auto& n : e.neurons)
            for (const auto& s : n.top_steps)
                if (s.episode >= e.episodes.size() || s.step >= e.episodes[s.episode].activations.size()) __builtin_trap();
        for (const auto& ep : e.episodes)
            for (const auto& a : ep.activations)
                if (a.size() != e.neurons.size()) __builtin_trap();
    } catch (const interp::Error&) {
    }
    return 0;
}
