// libFuzzer target for the safetensors header and offset parser. Whatever the bytes, the parser
// must either throw interp::Error or return offsets that lie inside the buffer: on success every
// tensor's first and last byte is read, so AddressSanitizer reports any range the checks let by.
#include <cstddef>
#include <cstdint>

#include "src/core/error.h"
#include "src/core/safetensors.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    try {
        interp::SafetensorsHeader h = interp::safetensors_parse(data, size, "fuzz.safetensors");
        volatile uint8_t sink = 0;
        for (const auto& t : h.tensors) {
            if (t.nbytes() == 0) continue;
            sink = sink + data[h.data_start + t.begin];
            sink = sink + data[h.data_start + t.end - 1];
            if (t.nbytes() != t.numel() * interp::dtype_size(t.dtype)) __builtin_trap();
        }
    } catch (const interp::Error&) {
    }
    return 0;
}
