// libFuzzer target for the GGUF reader (src/core/gguf.h). Whatever the bytes, the parser must
// either throw interp::Error or return tensors whose bytes lie inside the buffer: on success every
// tensor's first and last byte is read (AddressSanitizer reports a range the checks let by), its
// byte count is checked against its element count, and the dequantisable ones are converted
// whole, block by block.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "src/core/error.h"
#include "src/core/gguf.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    try {
        uint32_t version = 0;
        uint64_t alignment = 0;
        std::vector<std::pair<std::string, interp::GgufValue>> kv;
        std::vector<interp::GgufTensor> tensors;
        interp::gguf_parse(data, size, "fuzz.gguf", version, alignment, kv, tensors);
        volatile uint8_t sink = 0;
        for (const auto& t : tensors) {
            if (t.nbytes != interp::ggml_bytes(t.type, t.numel())) __builtin_trap();
            if (t.nbytes == 0) continue;
            if (t.data < data || t.data + t.nbytes > data + size) __builtin_trap();
            sink = sink + t.data[0];
            sink = sink + t.data[t.nbytes - 1];
            if (interp::ggml_dtype(t.type) && t.numel() <= (1 << 16)) {
                std::vector<float> out(t.numel());
                interp::gguf_dequantize(t.type, t.data, out.data(), t.numel());
            }
        }
    } catch (const interp::Error&) {
    }
    return 0;
}
