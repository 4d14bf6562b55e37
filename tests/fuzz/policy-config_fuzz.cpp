// libFuzzer target for a policy folder's config.json (src/policy/network-file.h, network_load):
// the fuzzed bytes are the config.json beside the model.safetensors of a tiny policy network
// (written once per process with network_save). Any input must load or throw interp::Error; another
// exception, a crash or an allocation the file cannot back is a bug.
#include <cstddef>
#include <cstdint>

#include "fuzz-files.h"
#include "src/core/error.h"
#include "src/policy/network-file.h"

namespace {

// The tiny network: 1 layer, d_model 8, 2 heads over 1 key/value head, 16 vocabulary rows, and a
// projector of 2 prefix vectors from 3 inputs through 4 hidden units.
interp::policy::NetworkConfig tiny() {
    interp::policy::NetworkConfig c;
    c.vocab = 16, c.d_model = 8, c.n_layers = 1, c.n_heads = 2, c.n_kv_heads = 1, c.d_ff = 16, c.max_positions = 8;
    c.n_prefix = 2, c.obs_dim = 3, c.projector_hidden = 4;
    return c;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    static const std::filesystem::path dir = [] {
        auto d = fuzz::temp_dir() / "policy";
        interp::policy::network_save(interp::policy::Network<float>(tiny()), d.string());
        return d;
    }();
    fuzz::write_file(dir / "config.json", data, size);
    try {
        interp::policy::network_load(dir.string());
    } catch (const interp::Error&) {
    }
    return 0;
}
