#include "src/core/dtype.h"

#include <bit>
#include <cmath>
#include <cstring>
#include <limits>
#include <vector>

#include <doctest/doctest.h>

using namespace interp;

TEST_CASE("dtype: names and sizes of every safetensors dtype") {
    for (const char* name : {"BOOL", "U8", "I8", "U16", "I16", "F16", "BF16", "U32", "I32", "F32", "U64", "I64", "F64",
                             "F8_E4M3", "F8_E5M2"}) {
        auto t = dtype_from_name(name);
        REQUIRE(t);
        CHECK(dtype_name(*t) == name);
    }
    CHECK_FALSE(dtype_from_name("Q4_0"));
    CHECK_FALSE(dtype_from_name("f32"));  // names are case-sensitive, as in the format
    CHECK(dtype_size(DType::BF16) == 2);
    CHECK(dtype_size(DType::F64) == 8);
    CHECK(dtype_is_float_weight(DType::F16));
    CHECK_FALSE(dtype_is_float_weight(DType::I32));
}

TEST_CASE("dtype: bf16 known values and round to nearest even") {
    CHECK(f32_to_bf16(1.0f) == 0x3f80);
    CHECK(f32_to_bf16(-2.0f) == 0xc000);
    CHECK(bf16_to_f32(0x3f80) == 1.0f);
    // 1 + 2^-8 lies halfway between bf16 neighbours 1 and 1 + 2^-7: ties go to the even mantissa (1).
    CHECK(f32_to_bf16(1.0f + std::ldexp(1.0f, -8)) == 0x3f80);
    // 1 + 3 * 2^-8 is halfway between 1 + 2^-7 (odd) and 1 + 2^-6 (even): rounds up.
    CHECK(f32_to_bf16(1.0f + 3 * std::ldexp(1.0f, -8)) == 0x3f82);
    CHECK(std::isnan(bf16_to_f32(f32_to_bf16(std::numeric_limits<float>::quiet_NaN()))));
    CHECK(bf16_to_f32(f32_to_bf16(INFINITY)) == INFINITY);
}

TEST_CASE("dtype: every bf16 and f16 value survives a round trip through f32") {
    for (uint32_t h = 0; h < 65536; ++h) {
        float b = bf16_to_f32(static_cast<uint16_t>(h));
        if (!std::isnan(b)) REQUIRE(f32_to_bf16(b) == h);
        float f = f16_to_f32(static_cast<uint16_t>(h));
        if (!std::isnan(f)) REQUIRE(f32_to_f16(f) == h);
    }
}

TEST_CASE("dtype: f16 known values, subnormals, overflow") {
    CHECK(f32_to_f16(1.0f) == 0x3c00);
    CHECK(f32_to_f16(65504.0f) == 0x7bff);       // largest finite
    CHECK(f32_to_f16(65520.0f) == 0x7c00);       // rounds to infinity
    CHECK(f32_to_f16(std::ldexp(1.0f, -24)) == 0x0001);  // smallest subnormal
    CHECK(f32_to_f16(std::ldexp(1.0f, -26)) == 0x0000);  // below half of it: zero
    CHECK(f16_to_f32(0x0001) == std::ldexp(1.0f, -24));
    CHECK(f16_to_f32(0xc000) == -2.0f);
    // 1 + 2^-11 is halfway between 1 and 1 + 2^-10: ties to even.
    CHECK(f32_to_f16(1.0f + std::ldexp(1.0f, -11)) == 0x3c00);
}

TEST_CASE("dtype: bulk conversions match the scalar ones, at unaligned addresses too") {
    float src[7] = {0.1f, -3.5f, 1e-3f, 12345.f, -0.0f, 2.0f, 7.25f};
    for (DType t : {DType::F32, DType::F16, DType::BF16}) {
        unsigned char buffer[7 * 4 + 1];
        convert_from_f32(t, src, buffer + 1, 7);  // deliberately misaligned
        float back[7];
        convert_to_f32(t, buffer + 1, back, 7);
        for (int i = 0; i < 7; ++i) {
            float expected = t == DType::F32 ? src[i] : t == DType::F16 ? f16_to_f32(f32_to_f16(src[i]))
                                                                          : bf16_to_f32(f32_to_bf16(src[i]));
            CHECK(std::bit_cast<uint32_t>(back[i]) == std::bit_cast<uint32_t>(expected));
        }
    }
}

TEST_CASE("dtype: bulk f16 conversion gives every value's scalar bits, at an unaligned address") {
    // 65536 values, so the 8-wide hardware path (F16C) runs over all of them but the tail.
    std::vector<unsigned char> buffer(2 * 65536 + 1);
    for (uint32_t h = 0; h < 65536; ++h) std::memcpy(buffer.data() + 1 + 2 * h, &h, 2);
    std::vector<float> out(65536);
    convert_to_f32(DType::F16, buffer.data() + 1, out.data(), out.size());
    for (uint32_t h = 0; h < 65536; ++h) {
        const float expected = f16_to_f32(static_cast<uint16_t>(h));
        if (std::isnan(expected))
            REQUIRE(std::isnan(out[h]));
        else
            REQUIRE(std::bit_cast<uint32_t>(out[h]) == std::bit_cast<uint32_t>(expected));
    }
}
