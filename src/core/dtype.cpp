#include "src/core/dtype.h"

#include <bit>
#include <cassert>
#include <cmath>
#include <cstring>

namespace interp::inline core {

namespace {

struct DTypeInfo {
    DType type;
    std::string_view name;
    size_t size;
};

constexpr DTypeInfo kDTypes[] = {
    {DType::BOOL, "BOOL", 1}, {DType::U8, "U8", 1},           {DType::I8, "I8", 1},
    {DType::U16, "U16", 2},   {DType::I16, "I16", 2},         {DType::F16, "F16", 2},
    {DType::BF16, "BF16", 2}, {DType::U32, "U32", 4},         {DType::I32, "I32", 4},
    {DType::F32, "F32", 4},   {DType::U64, "U64", 8},         {DType::I64, "I64", 8},
    {DType::F64, "F64", 8},   {DType::F8_E4M3, "F8_E4M3", 1}, {DType::F8_E5M2, "F8_E5M2", 1},
};

const DTypeInfo& info(DType t) {
    for (const auto& d : kDTypes)
        if (d.type == t) return d;
    assert(false && "unlisted dtype");
    return kDTypes[0];
}

// Tensors in a safetensors file need not be aligned to their element size: go through memcpy.
uint16_t load_u16(const void* base, size_t i) {
    uint16_t v;
    std::memcpy(&v, static_cast<const uint8_t*>(base) + 2 * i, 2);
    return v;
}

void store_u16(void* base, size_t i, uint16_t v) { std::memcpy(static_cast<uint8_t*>(base) + 2 * i, &v, 2); }

}  // namespace

std::string_view dtype_name(DType t) { return info(t).name; }
size_t dtype_size(DType t) { return info(t).size; }

std::optional<DType> dtype_from_name(std::string_view s) {
    for (const auto& d : kDTypes)
        if (d.name == s) return d.type;
    return std::nullopt;
}

bool dtype_is_float_weight(DType t) { return t == DType::F32 || t == DType::F16 || t == DType::BF16; }

float bf16_to_f32(uint16_t h) { return std::bit_cast<float>(static_cast<uint32_t>(h) << 16); }

uint16_t f32_to_bf16(float f) {
    uint32_t u = std::bit_cast<uint32_t>(f);
    if ((u & 0x7fffffffu) > 0x7f800000u) return static_cast<uint16_t>((u >> 16) | 0x40);  // quiet NaN
    u += 0x7fffu + ((u >> 16) & 1u);  // round to nearest, ties to even
    return static_cast<uint16_t>(u >> 16);
}

float f16_to_f32(uint16_t h) {
    uint32_t sign = static_cast<uint32_t>(h & 0x8000u) << 16;
    uint32_t exp = (h >> 10) & 0x1fu;
    uint32_t mant = h & 0x3ffu;
    uint32_t bits;
    if (exp == 0x1f) {
        bits = sign | 0x7f800000u | (mant << 13);  // inf or NaN
    } else if (exp != 0) {
        bits = sign | ((exp + 112) << 23) | (mant << 13);
    } else if (mant == 0) {
        bits = sign;
    } else {  // subnormal: value is mant * 2^-24
        float v = std::ldexp(static_cast<float>(mant), -24);
        return sign ? -v : v;
    }
    return std::bit_cast<float>(bits);
}

uint16_t f32_to_f16(float f) {
    uint32_t u = std::bit_cast<uint32_t>(f);
    uint16_t sign = static_cast<uint16_t>((u >> 16) & 0x8000u);
    uint32_t abs = u & 0x7fffffffu;
    if (abs > 0x7f800000u) return sign | 0x7e00;  // NaN
    if (abs >= 0x477ff000u) return sign | 0x7c00;  // rounds to >= 65520: infinity
    if (abs < 0x38800000u) {
        // Result is subnormal or zero: value / 2^-24, rounded to nearest even.
        float v = std::bit_cast<float>(abs);
        float scaled = v * 16777216.0f;  // 2^24, exact
        return sign | static_cast<uint16_t>(std::nearbyint(scaled));
    }
    uint32_t rounded = abs + 0xfffu + ((abs >> 13) & 1u);
    return sign | static_cast<uint16_t>((rounded - (112u << 23)) >> 13);
}

void convert_to_f32(DType src_type, const void* src, float* dst, size_t n) {
    switch (src_type) {
        case DType::F32:
            std::memcpy(dst, src, n * sizeof(float));
            return;
        case DType::BF16:
            for (size_t i = 0; i < n; ++i) dst[i] = bf16_to_f32(load_u16(src, i));
            return;
        case DType::F16:
            for (size_t i = 0; i < n; ++i) dst[i] = f16_to_f32(load_u16(src, i));
            return;
        default:
            assert(false && "convert_to_f32: not a float weight dtype");
    }
}

void convert_from_f32(DType dst_type, const float* src, void* dst, size_t n) {
    switch (dst_type) {
        case DType::F32:
            std::memcpy(dst, src, n * sizeof(float));
            return;
        case DType::BF16:
            for (size_t i = 0; i < n; ++i) store_u16(dst, i, f32_to_bf16(src[i]));
            return;
        case DType::F16:
            for (size_t i = 0; i < n; ++i) store_u16(dst, i, f32_to_f16(src[i]));
            return;
        default:
            assert(false && "convert_from_f32: not a float weight dtype");
    }
}

}  // namespace interp::core
