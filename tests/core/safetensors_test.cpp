#include "src/core/safetensors.h"

#include <cstring>

#include <doctest/doctest.h>

#include "helpers.h"
#include "src/core/error.h"

using namespace interp;

namespace {

SafetensorsHeader parse(const std::string& bytes) {
    return safetensors_parse(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size(), "x.safetensors");
}

// The message safetensors_parse throws for `bytes`, or "" if it parses.
std::string error_of(const std::string& bytes) {
    try {
        parse(bytes);
    } catch (const Error& e) {
        return e.what();
    }
    return "";
}

std::string floats(std::initializer_list<float> values) {
    std::string s(values.size() * 4, '\0');
    size_t i = 0;
    for (float v : values) std::memcpy(&s[4 * i++], &v, 4);
    return s;
}

}  // namespace

TEST_CASE("safetensors: a hand-assembled file parses, tensors sorted by offset") {
    // Bytes laid out by hand: b (2 F32) first in the data section, then a (2x2 BF16).
    const std::string header =
        R"({"a":{"dtype":"BF16","shape":[2,2],"data_offsets":[8,16]},)"
        R"("__metadata__":{"format":"pt"},"b":{"dtype":"F32","shape":[2],"data_offsets":[0,8]}})";
    const std::string data = floats({1.5f, -2.0f}) + std::string("\x80\x3f\x00\x40\x00\x00\x80\xbf", 8);
    test::TempDir dir;
    test::write_file(dir / "t.safetensors", test::safetensors_bytes(header, data));
    SafetensorsFile file((dir / "t.safetensors").string());
    REQUIRE(file.tensors().size() == 2);
    CHECK(file.tensors()[0].name == "b");
    CHECK(file.tensors()[1].name == "a");
    CHECK(file.metadata().at("format") == "pt");
    const TensorInfo* a = file.find("a");
    REQUIRE(a);
    CHECK(a->dtype == DType::BF16);
    CHECK(a->shape == std::vector<int64_t>{2, 2});
    float values[4];
    convert_to_f32(DType::BF16, file.data(*a), values, 4);
    CHECK(values[0] == 1.0f);
    CHECK(values[1] == 2.0f);
    CHECK(values[2] == 0.0f);
    CHECK(values[3] == -1.0f);
    float b[2];
    convert_to_f32(DType::F32, file.data(*file.find("b")), b, 2);
    CHECK(b[0] == 1.5f);
    CHECK(b[1] == -2.0f);
    CHECK(file.find("c") == nullptr);
}

TEST_CASE("safetensors: empty header, scalars and zero-size tensors are valid") {
    CHECK(parse(test::safetensors_bytes("{}", "")).tensors.empty());
    auto h = parse(test::safetensors_bytes(
        R"({"s":{"dtype":"F32","shape":[],"data_offsets":[0,4]},"e":{"dtype":"F16","shape":[0,3],"data_offsets":[4,4]}})",
        floats({3.0f})));
    CHECK(h.tensors.size() == 2);
}

TEST_CASE("safetensors: the writer's files read back, with an 8-byte aligned data section") {
    test::TempDir dir;
    SafetensorsWriter w;
    w.set_metadata("schema", "test/1");
    w.add("x", DType::F32, {3}, [](uint8_t* dst) {
        float v[3] = {1, 2, 3};
        std::memcpy(dst, v, sizeof v);
    });
    w.add("y", DType::I32, {2, 1}, [](uint8_t* dst) {
        int32_t v[2] = {-7, 9};
        std::memcpy(dst, v, sizeof v);
    });
    w.write((dir / "w.safetensors").string());
    SafetensorsFile file((dir / "w.safetensors").string());
    CHECK(file.metadata().at("schema") == "test/1");
    const auto* y = file.find("y");
    REQUIRE(y);
    int32_t v[2];
    std::memcpy(v, file.data(*y), 8);
    CHECK(v[0] == -7);
    CHECK(v[1] == 9);
    const std::string bytes = test::read_file(dir / "w.safetensors");
    uint64_t n = 0;
    std::memcpy(&n, bytes.data(), 8);
    CHECK((8 + n) % 8 == 0);
    CHECK(bytes.size() == 8 + n + 20);
}

TEST_CASE("safetensors: every malformed header gets one message naming the file and the fault") {
    const std::string ok_entry = R"("t":{"dtype":"F32","shape":[2],"data_offsets":[0,8]})";
    const std::string data8(8, '\0');
    struct Case {
        const char* what;
        std::string bytes;
        const char* message;
    };
    const Case cases[] = {
        {"truncated", "abc", "x.safetensors: truncated: 3 bytes, too short for a safetensors header"},
        {"header length past end", std::string("\xff\x00\x00\x00\x00\x00\x00\x00{}", 10),
         "x.safetensors: header length 255 runs past the end of the file (size 10)"},
        {"huge header length", std::string("\xff\xff\xff\xff\xff\xff\xff\xff{}", 10),
         "x.safetensors: header length 18446744073709551615 runs past the end of the file (size 10)"},
        {"not JSON", test::safetensors_bytes("{\"t\": [1,", ""), "x.safetensors: header is not valid JSON: "},
        {"not an object", test::safetensors_bytes("[1, 2]", ""), "x.safetensors: header is not a JSON object"},
        {"entry not an object", test::safetensors_bytes(R"({"t": 3})", ""),
         "x.safetensors: tensor 't': entry is not a JSON object"},
        {"missing dtype", test::safetensors_bytes(R"({"t":{"shape":[2],"data_offsets":[0,8]}})", data8),
         "x.safetensors: tensor 't': missing 'dtype'"},
        {"unknown dtype", test::safetensors_bytes(R"({"t":{"dtype":"Q4","shape":[2],"data_offsets":[0,8]}})", data8),
         "x.safetensors: tensor 't': unknown dtype 'Q4'"},
        {"negative dimension", test::safetensors_bytes(R"({"t":{"dtype":"F32","shape":[-2],"data_offsets":[0,8]}})", data8),
         "x.safetensors: tensor 't': 'shape' must hold non-negative integers"},
        {"offsets not a pair", test::safetensors_bytes(R"({"t":{"dtype":"F32","shape":[2],"data_offsets":[0]}})", data8),
         "x.safetensors: tensor 't': 'data_offsets' must be two non-negative integers"},
        {"offsets out of order", test::safetensors_bytes(R"({"t":{"dtype":"F32","shape":[2],"data_offsets":[8,0]}})", data8),
         "x.safetensors: tensor 't': data_offsets [8,0) out of order (end before begin)"},
        {"size mismatch", test::safetensors_bytes(R"({"t":{"dtype":"BF16","shape":[2],"data_offsets":[0,8]}})", data8),
         "x.safetensors: tensor 't': shape [2] of BF16 is 4 bytes but data_offsets [0,8) span 8"},
        {"shape overflow",
         test::safetensors_bytes(R"({"t":{"dtype":"F32","shape":[4294967296,4294967296],"data_offsets":[0,8]}})", data8),
         "x.safetensors: tensor 't': shape [4294967296, 4294967296] is too large"},
        {"past end of file", test::safetensors_bytes(R"({"t":{"dtype":"F32","shape":[4],"data_offsets":[0,16]}})", data8),
         "x.safetensors: tensor 't': data_offsets [0,16) past end of file"},
        {"overlap",
         test::safetensors_bytes("{" + ok_entry + R"(,"u":{"dtype":"F32","shape":[1],"data_offsets":[4,8]}})", data8),
         "x.safetensors: tensor 'u': data_offsets [4,8) overlap tensor 't' [0,8)"},
        {"metadata not strings", test::safetensors_bytes(R"({"__metadata__":{"k":1}})", ""),
         "x.safetensors: '__metadata__' entry 'k' is not a string"},
    };
    for (const auto& c : cases) {
        CAPTURE(c.what);
        const std::string message = error_of(c.bytes);
        CHECK(message.find(c.message) == 0);
        CHECK(message.find('\n') == std::string::npos);
    }
}
