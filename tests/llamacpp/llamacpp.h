// llama.cpp's own prebuilt libraries for the tests that check interp against it (fetch.sh brings
// them from npm, pinned, into the build folder once). A test calls ggml() and skips visibly when
// it is null: the registry could not be reached.
#pragma once

#include <cstdint>
#include <string>

namespace test::llamacpp {

// The folder holding libggml-base.so and libllama.*.so, or "" with the reason in `why`.
std::string libraries(std::string& why);

// ggml's reference block functions (ggml-quants.h's signatures), from libggml-base.so.
struct Ggml {
    void (*dequantize_row_q8_0)(const void* x, float* y, int64_t k);
    void (*dequantize_row_q4_K)(const void* x, float* y, int64_t k);
    void (*dequantize_row_q6_K)(const void* x, float* y, int64_t k);
    void (*quantize_row_q8_0_ref)(const float* x, void* y, int64_t k);
    void (*quantize_row_q4_K_ref)(const float* x, void* y, int64_t k);
    void (*quantize_row_q6_K_ref)(const float* x, void* y, int64_t k);
};
// Loaded once; null (and `why` set) when the libraries are not there.
const Ggml* ggml(std::string& why);

}  // namespace test::llamacpp
