// Element types of safetensors files, the block types GGUF files add (ggml's Q8_0, Q4_K, Q6_K),
// and conversions between the weight formats the pipeline reads. Conversions to the narrow float
// formats round to nearest, ties to even. A block type holds its elements in blocks along a row
// (Q8_0: 32 per 34 bytes; Q4_K: 256 per 144; Q6_K: 256 per 210): it is read and written whole
// blocks at a time, and has no per-element size (dtype_size is 0; use dtype_bytes).
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string_view>

namespace interp::inline core {

// Every dtype the safetensors format defines, so that any valid file's header parses.
// The block types after them come from GGUF files only.
enum class DType { BOOL, U8, I8, U16, I16, F16, BF16, U32, I32, F32, U64, I64, F64, F8_E4M3, F8_E5M2, Q8_0, Q4_K, Q6_K };

std::string_view dtype_name(DType t);                      // "BF16"
std::optional<DType> dtype_from_name(std::string_view s);  // a safetensors dtype; nullopt when unknown (or a block type)
size_t dtype_size(DType t);                                // bytes per element; 0 for a block type
int64_t dtype_block(DType t);                              // elements per block: 1, or 32 / 256
uint64_t dtype_bytes(DType t, int64_t n);                  // bytes of n elements (whole blocks)
bool dtype_is_float_weight(DType t);                       // F32, F16 or BF16
bool dtype_is_weight(DType t);                             // those and the block types

float bf16_to_f32(uint16_t h);
uint16_t f32_to_bf16(float f);
float f16_to_f32(uint16_t h);
uint16_t f32_to_f16(float f);

// Converts n elements of a weight dtype at src to f32 at dst (for a block type, n whole blocks
// from a block's start, dequantised as ggml does).
void convert_to_f32(DType src_type, const void* src, float* dst, size_t n);
// Converts n f32 values to a weight dtype at dst (a block type: whole blocks). Q8_0 is quantised
// as ggml's reference quantiser does, byte for byte; Q4_K and Q6_K by interp's own least-squares
// fit of each sub-block (dtype.cpp), whose error is that of ggml's reference quantisers or less.
void convert_from_f32(DType dst_type, const float* src, void* dst, size_t n);

}  // namespace interp::core
