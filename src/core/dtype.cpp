#include "src/core/dtype.h"

#include <algorithm>
#include <bit>
#include <cassert>
#include <cmath>
#include <cstring>

#include <immintrin.h>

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

// The quantisers below choose each sub-block's scale (and Q4_K's offset) by least squares: for a
// few candidate scales around the range's, round every value, solve for the scale (and offset)
// that fit those integers best, and keep the candidate with the smallest squared error. Then the
// sub-blocks' scales are themselves quantised against the block's f16 scale, and the values are
// rounded once more against the scales as stored.
constexpr int kScaleCandidates = 21;  // candidate levels: the range's own, ±0.1 steps to ±1 level

int clamp_round(float v, int lo, int hi) { return std::clamp(static_cast<int>(std::lround(v)), lo, hi); }

// Q4_K's sub-block of 32: x ≈ s·q − m, q in [0, 15], s ≥ 0, m ≥ 0 (the offset −m is never above 0,
// so that the format's unsigned min can hold it).
void q4k_fit(const float* x, float& s_best, float& m_best) {
    float lo = 0, hi = x[0];
    for (int i = 0; i < 32; ++i) lo = std::min(lo, x[i]), hi = std::max(hi, x[i]);
    s_best = 0, m_best = -lo;
    if (hi <= lo) return;
    double best = INFINITY;
    for (int c = 0; c < kScaleCandidates; ++c) {
        const float levels = 15 + 0.1f * (c - kScaleCandidates / 2);
        const float inv = levels / (hi - lo);
        double sq = 0, sqq = 0, sx = 0, sqx = 0;
        int q[32];
        for (int i = 0; i < 32; ++i) {
            q[i] = clamp_round((x[i] - lo) * inv, 0, 15);
            sq += q[i], sqq += double(q[i]) * q[i], sx += x[i], sqx += double(q[i]) * x[i];
        }
        // Least squares of x = s q + b over (s, b). When every q is the same the pair is not
        // determined, and b > 0 is not representable: then b = 0 and s alone is fitted.
        const double det = 32 * sqq - sq * sq;
        double s = det > 0 ? (32 * sqx - sq * sx) / det : 0, b = det > 0 ? (sx - s * sq) / 32 : 1;
        if (b > 0) b = 0, s = sqq > 0 ? sqx / sqq : 0;
        if (s < 0) continue;
        double err = 0;
        for (int i = 0; i < 32; ++i) err += (s * q[i] + b - x[i]) * (s * q[i] + b - x[i]);
        if (err < best) best = err, s_best = static_cast<float>(s), m_best = static_cast<float>(-b);
    }
}

void q4k_quantise(const float* x, uint8_t* b) {
    float s[8], m[8], s_max = 0, m_max = 0;
    for (int j = 0; j < 8; ++j) {
        q4k_fit(x + 32 * j, s[j], m[j]);
        s_max = std::max(s_max, s[j]), m_max = std::max(m_max, m[j]);
    }
    const uint16_t dh = f32_to_f16(s_max / 63), mh = f32_to_f16(m_max / 63);
    const float d = f16_to_f32(dh), dmin = f16_to_f32(mh);
    store_u16(b, 0, dh);
    store_u16(b, 1, mh);
    uint8_t* scales = b + 4;
    std::memset(scales, 0, 12);
    int sc[8], mn[8];
    for (int j = 0; j < 8; ++j) {
        sc[j] = d > 0 ? clamp_round(s[j] / d, 0, 63) : 0;
        mn[j] = dmin > 0 ? clamp_round(m[j] / dmin, 0, 63) : 0;
        if (j < 4) {
            scales[j] |= sc[j], scales[j + 4] |= mn[j];
        } else {
            scales[j + 4] = static_cast<uint8_t>((sc[j] & 0xF) | ((mn[j] & 0xF) << 4));
            scales[j - 4] |= (sc[j] >> 4) << 6;
            scales[j] |= (mn[j] >> 4) << 6;
        }
    }
    uint8_t* q = b + 16;
    for (int j = 0; j < 8; j += 2, q += 32) {
        for (int l = 0; l < 32; ++l) {
            int v[2];
            for (int h = 0; h < 2; ++h) {
                const float step = d * sc[j + h], off = dmin * mn[j + h];
                v[h] = step > 0 ? clamp_round((x[32 * (j + h) + l] + off) / step, 0, 15) : 0;
            }
            q[l] = static_cast<uint8_t>(v[0] | (v[1] << 4));
        }
    }
}

// Q6_K's sub-block of 16: x ≈ s·q, q in [−32, 31]; the value of largest magnitude maps to −32
// (the wider side) for the range's own candidate.
float q6k_fit(const float* x) {
    float peak = 0;
    for (int i = 0; i < 16; ++i)
        if (std::fabs(x[i]) > std::fabs(peak)) peak = x[i];
    if (peak == 0) return 0;
    double best = INFINITY;
    float s_best = 0;
    for (int c = 0; c < kScaleCandidates; ++c) {
        const float inv = -(32 + 0.1f * (c - kScaleCandidates / 2)) / peak;
        double sqq = 0, sqx = 0;
        int q[16];
        for (int i = 0; i < 16; ++i) {
            q[i] = clamp_round(x[i] * inv, -32, 31);
            sqq += double(q[i]) * q[i], sqx += double(q[i]) * x[i];
        }
        const double s = sqq > 0 ? sqx / sqq : 0;
        double err = 0;
        for (int i = 0; i < 16; ++i) err += (s * q[i] - x[i]) * (s * q[i] - x[i]);
        if (err < best) best = err, s_best = static_cast<float>(s);
    }
    return s_best;
}

void q6k_quantise(const float* x, uint8_t* b) {
    float s[16], s_max = 0;
    for (int j = 0; j < 16; ++j) s[j] = q6k_fit(x + 16 * j), s_max = std::max(s_max, std::fabs(s[j]));
    const uint16_t dh = f32_to_f16(s_max / 127);
    const float d = f16_to_f32(dh);
    auto* sc = reinterpret_cast<int8_t*>(b + 192);
    int q[256];
    for (int j = 0; j < 16; ++j) {
        sc[j] = static_cast<int8_t>(d > 0 ? clamp_round(s[j] / d, -127, 127) : 0);
        const float step = d * sc[j];
        for (int i = 0; i < 16; ++i) q[16 * j + i] = (step != 0 ? clamp_round(x[16 * j + i] / step, -32, 31) : 0) + 32;
    }
    store_u16(b, 104, dh);  // bytes 208-209
    uint8_t* ql = b;
    uint8_t* qh = b + 128;
    for (int n = 0; n < 256; n += 128, ql += 64, qh += 32) {
        for (int l = 0; l < 32; ++l) {
            const int q1 = q[n + l], q2 = q[n + l + 32], q3 = q[n + l + 64], q4 = q[n + l + 96];
            ql[l] = static_cast<uint8_t>((q1 & 0xF) | ((q3 & 0xF) << 4));
            ql[l + 32] = static_cast<uint8_t>((q2 & 0xF) | ((q4 & 0xF) << 4));
            qh[l] = static_cast<uint8_t>((q1 >> 4) | ((q2 >> 4) << 2) | ((q3 >> 4) << 4) | ((q4 >> 4) << 6));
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
        case DType::F16: {
            size_t i = 0;
#if defined(__F16C__)
            // 8 at a time in hardware (f16_to_f32 is branchy scalar code): the same values, a
            // signalling NaN coming out quiet.
            const auto* bytes = static_cast<const uint8_t*>(src);
            for (; i + 8 <= n; i += 8)
                _mm256_storeu_ps(dst + i, _mm256_cvtph_ps(_mm_loadu_si128(reinterpret_cast<const __m128i*>(bytes + 2 * i))));
#endif
            for (; i < n; ++i) dst[i] = f16_to_f32(load_u16(src, i));
            return;
        }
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
        case DType::Q4_K:
            for (size_t k = 0; k < n / 256; ++k) q4k_quantise(src + k * 256, static_cast<uint8_t*>(dst) + k * 144);
            return;
        case DType::Q6_K:
            for (size_t k = 0; k < n / 256; ++k) q6k_quantise(src + k * 256, static_cast<uint8_t*>(dst) + k * 210);
            return;
        default:
            assert(false && "convert_from_f32: not a weight dtype");
    }
}

}  // namespace interp::core
