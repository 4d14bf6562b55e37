// libFuzzer target for the GGUF reader (src/core/gguf.h). Whatever the bytes, the parser must
// either throw interp::Error or return tensors whose bytes lie inside the buffer: on success every
// tensor's first and last byte is read (AddressSanitizer reports a range the checks let by), its
// byte count is checked against its element count, and the dequantisable ones are converted
// whole, block by block. A file that parses is then read as a LLaMA checkpoint's config and
// vocabulary (model/gguf-model.h) from a copy in memory-backed /dev/shm: that too must either
// throw interp::Error or succeed.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>
#include <unistd.h>
#include <vector>

#include "src/core/error.h"
#include "src/core/gguf.h"
#include "src/model/gguf-model.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    static const std::string path = "/dev/shm/interp-gguf-fuzz-" + std::to_string(getpid()) + ".gguf";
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
        if (std::FILE* f = std::fopen(path.c_str(), "wb")) {
            std::fwrite(data, 1, size, f);
            std::fclose(f);
            const interp::GgufFile file(path);
            const interp::model::LlamaConfig c = interp::model::gguf_llama_config(file);
            (void)interp::model::gguf_tokenizer(file, c.vocab_size);
        }
    } catch (const interp::Error&) {
    }
    std::remove(path.c_str());  // the file is closed by now
    return 0;
}
