// Element types of safetensors files and conversions between the float formats the pipeline
// reads (F32, F16, BF16). Conversions to the narrow formats round to nearest, ties to even.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string_view>

namespace interp::inline core {

// Every dtype the safetensors format defines, so that any valid file's header parses.
enum class DType { BOOL, U8, I8, U16, I16, F16, BF16, U32, I32, F32, U64, I64, F64, F8_E4M3, F8_E5M2 };

std::string_view dtype_name(DType t);                      // "BF16"
std::optional<DType> dtype_from_name(std::string_view s);  // nullopt when unknown
size_t dtype_size(DType t);                                // bytes per element
bool dtype_is_float_weight(DType t);                       // F32, F16 or BF16

float bf16_to_f32(uint16_t h);
uint16_t f32_to_bf16(float f);
float f16_to_f32(uint16_t h);
uint16_t f32_to_f16(float f);

// Converts n elements of a float weight dtype at src to f32 at dst.
void convert_to_f32(DType src_type, const void* src, float* dst, size_t n);
// Converts n f32 values to a float weight dtype (F32, F16 or BF16) at dst.
void convert_from_f32(DType dst_type, const float* src, void* dst, size_t n);

}  // namespace interp::core
