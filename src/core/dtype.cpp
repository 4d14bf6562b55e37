#include "src/core/dtype.h"

#include <algorithm>
#include <bit>
#include <cassert>
#include <cmath>
#include <cstring>

namespace interp::inline core {

namespace {

struct DTypeInfo {
    DType type;
    std::string_view name;
    size_t size;          // per element; 0 for a block type
    int64_t block = 1;    // elements per block
    uint64_t block_bytes = 0;
};

constexpr DTypeInfo kDTypes[] = {
    {DType::BOOL, "BOOL", 1}, {DType::U8, "U8", 1},           {DType::I8, "I8", 1},
    {DType::U16, "U16", 2},   {DType::I16, "I16", 2},         {DType::F16, "F16", 2},
    {DType::BF16, "BF16", 2}, {DType::U32, "U32", 4},         {DType::I32, "I32", 4},
    {DType::F32, "F32", 4},   {DType::U64, "U64", 8},         {DType::I64, "I64", 8},
    {DType::F64, "F64", 8},   {DType::F8_E4M3, "F8_E4M3", 1}, {DType::F8_E5M2, "F8_E5M2", 1},
    {DType::Q8_0, "Q8_0", 0, 32, 34}, {DType::Q4_K, "Q4_K", 0, 256, 144}, {DType::Q6_K, "Q6_K", 0, 256, 210},
};

bool block_type(DType t) { return t == DType::Q8_0 || t == DType::Q4_K || t == DType::Q6_K; }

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

float f16_at(const uint8_t* p) { return f16_to_f32(load_u16(p, 0)); }

// A Q4_K sub-block's 6-bit scale and min, packed 12 bytes for 8 sub-blocks: the first four in
// the low 6 bits of bytes 0-3 (scales) and 4-7 (mins), the last four split between the low and
// high nibbles of bytes 8-11 and the top 2 bits of bytes 0-7.
void q4k_scale_min(int j, const uint8_t* s, int& scale, int& min) {
    if (j < 4) {
        scale = s[j] & 63;
        min = s[j + 4] & 63;
    } else {
        scale = (s[j + 4] & 0xF) | ((s[j - 4] >> 6) << 4);
        min = (s[j + 4] >> 4) | ((s[j] >> 6) << 4);
    }
}

// Q4_K: d, dmin (f16), 12 bytes of scales and mins, 128 bytes of 4-bit values. Each 64 values
// use two sub-blocks: the low nibbles of 32 bytes with the first, the high nibbles with the second.
void q4k_block(const uint8_t* b, float* y) {
    const float d = f16_at(b), dmin = f16_at(b + 2);
    const uint8_t* scales = b + 4;
    const uint8_t* q = b + 16;
    for (int j = 0; j < 256; j += 64, q += 32) {
        int sc, m;
        q4k_scale_min(j / 32, scales, sc, m);
        const float d1 = d * sc, m1 = dmin * m;
        q4k_scale_min(j / 32 + 1, scales, sc, m);
        const float d2 = d * sc, m2 = dmin * m;
        for (int l = 0; l < 32; ++l) y[j + l] = d1 * (q[l] & 0xF) - m1;
        for (int l = 0; l < 32; ++l) y[j + 32 + l] = d2 * (q[l] >> 4) - m2;
    }
}

// Q6_K: 128 bytes of low 4 bits, 64 of high 2 bits, 16 int8 scales (one per 16 values), d (f16).
// Each half of 128 values takes 64 low bytes and 32 high bytes: four values per l, 32 apart.
void q6k_block(const uint8_t* b, float* y) {
    const uint8_t* ql = b;
    const uint8_t* qh = b + 128;
    const auto* sc = reinterpret_cast<const int8_t*>(b + 192);
    const float d = f16_at(b + 208);
    for (int n = 0; n < 256; n += 128, ql += 64, qh += 32, sc += 8) {
        for (int l = 0; l < 32; ++l) {
            const int is = l / 16;
            const int q1 = ((ql[l] & 0xF) | (((qh[l] >> 0) & 3) << 4)) - 32;
            const int q2 = ((ql[l + 32] & 0xF) | (((qh[l] >> 2) & 3) << 4)) - 32;
            const int q3 = ((ql[l] >> 4) | (((qh[l] >> 4) & 3) << 4)) - 32;
            const int q4 = ((ql[l + 32] >> 4) | (((qh[l] >> 6) & 3) << 4)) - 32;
            y[n + l] = d * sc[is] * q1;
            y[n + l + 32] = d * sc[is + 2] * q2;
            y[n + l + 64] = d * sc[is + 4] * q3;
            y[n + l + 96] = d * sc[is + 6] * q4;
        }
    }
}

}  // namespace

std::string_view dtype_name(DType t) { return info(t).name; }
size_t dtype_size(DType t) { return info(t).size; }
int64_t dtype_block(DType t) { return info(t).block; }
uint64_t dtype_bytes(DType t, int64_t n) {
    const DTypeInfo& d = info(t);
    return d.block == 1 ? static_cast<uint64_t>(n) * d.size : static_cast<uint64_t>(n / d.block) * d.block_bytes;
}

std::optional<DType> dtype_from_name(std::string_view s) {
    for (const auto& d : kDTypes)
        if (d.name == s && !block_type(d.type)) return d.type;
    return std::nullopt;
}

bool dtype_is_float_weight(DType t) { return t == DType::F32 || t == DType::F16 || t == DType::BF16; }
bool dtype_is_weight(DType t) { return dtype_is_float_weight(t) || block_type(t); }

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
        case DType::Q8_0: {
            const auto* b = static_cast<const uint8_t*>(src);
            for (size_t k = 0; k < n / 32; ++k, b += 34) {
                const float d = f16_at(b);
                const auto* q = reinterpret_cast<const int8_t*>(b + 2);
                for (int j = 0; j < 32; ++j) dst[k * 32 + j] = d * q[j];
            }
            return;
        }
        case DType::Q4_K:
            for (size_t k = 0; k < n / 256; ++k) q4k_block(static_cast<const uint8_t*>(src) + k * 144, dst + k * 256);
            return;
        case DType::Q6_K:
            for (size_t k = 0; k < n / 256; ++k) q6k_block(static_cast<const uint8_t*>(src) + k * 210, dst + k * 256);
            return;
        default:
            assert(false && "convert_to_f32: not a weight dtype");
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
        case DType::Q8_0: {
            // ggml's reference: d = max|x| / 127, q = round(x / d) (halves away from zero).
            auto* b = static_cast<uint8_t*>(dst);
            for (size_t k = 0; k < n / 32; ++k, src += 32, b += 34) {
                float amax = 0;
                for (int j = 0; j < 32; ++j) amax = std::max(amax, std::fabs(src[j]));
                const float d = amax / 127, id = d != 0 ? 1 / d : 0;
                store_u16(b, 0, f32_to_f16(d));
                for (int j = 0; j < 32; ++j) b[2 + j] = static_cast<uint8_t>(static_cast<int8_t>(std::round(src[j] * id)));
            }
            return;
        }
        default:
            assert(false && "convert_from_f32: not F32, F16, BF16 or Q8_0");
    }
}

}  // namespace interp::core
