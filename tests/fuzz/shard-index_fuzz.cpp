// libFuzzer target for model.safetensors.index.json: the fuzzed bytes are the shard index of a
// tiny two-shard checkpoint (tiny-model.h; the shards hold 5 and 7 tensors), opened as every
// command opens a model. Any input must load or throw interp::Error.
#include <cstddef>
#include <cstdint>

#include "fuzz-files.h"
#include "model-load.h"
#include "src/core/error.h"
#include "tiny-model.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    static const std::filesystem::path dir = [] {
        auto d = fuzz::temp_dir() / "model";
        fuzz::write_tiny_weights(d, 5);
        fuzz::write_file(d / "config.json", fuzz::kTinyConfig);
        return d;
    }();
    fuzz::open_with_file(dir, "model.safetensors.index.json", data, size);
    return 0;
}
