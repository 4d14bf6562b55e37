// libFuzzer target for RL controller files (interp.rl/1) as `interp eval --controller rl:PATH`
// and the paper-table job read them (steer/rl.h, rl_parse: the PPO networks, normalisers and
// meta), then checked against a set and a policy as eval checks them. Any input must load or throw
// interp::Error; another exception, a crash or a hang is a bug.
#include <cstddef>
#include <cstdint>
#include <string>

#include "src/core/error.h"
#include "src/steer/rl.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    try {
        const interp::steer::RlPolicy rl = interp::steer::rl_parse(std::string(reinterpret_cast<const char*>(data), size), "rl.json");
        interp::steer::rl_check_fit(rl, rl.meta.quantity, rl.meta.neurons, rl.meta.policy_fingerprint);
        if (!rl.trainer) __builtin_trap();
    } catch (const interp::Error&) {
    }
    return 0;
}
