// GGUF (src/core/gguf.h): a written file reads back; every fault llama.cpp's loader refuses is
// one line naming the key or tensor; the block types dequantise as ggml itself does, bit for bit
// (checked against llama.cpp's own libggml-base.so, fetched from npm).
#include <doctest/doctest.h>

#include <cmath>
#include <cstring>
#include <random>

#include "helpers.h"
#include "llamacpp/llamacpp.h"
#include "src/core/dtype.h"
#include "src/core/gguf.h"

using interp::GgmlType;
using interp::GgufFile;
using interp::GgufValue;
using interp::GgufValueType;
using interp::GgufWriter;

namespace {

std::vector<float> random_floats(size_t n, uint32_t seed, float scale = 1) {
    std::mt19937 rng(seed);
    std::normal_distribution<float> normal(0, scale);
    std::vector<float> v(n);
    for (float& x : v) x = normal(rng);
    return v;
}

GgufValue array_of(GgufValueType element, std::vector<int64_t> ints, std::vector<double> floats = {}, std::vector<std::string> strings = {}) {
    GgufValue v;
    v.type = GgufValueType::array;
    v.element = element;
    v.ints = std::move(ints);
    v.floats = std::move(floats);
    v.strings = std::move(strings);
    return v;
}

// A small file: metadata of several types and four tensors, the second named "tensor.beta".
GgufWriter small_writer(const std::vector<float>& values) {
    GgufWriter w;
    w.set_string("general.architecture", "llama");
    w.set_u32("llama.block_count", 2);
    w.set_i32("answer", -42);
    w.set_f32("llama.rope.freq_base", 10000.5f);
    w.set_bool("flag", true);
    w.set("tokens", array_of(GgufValueType::string, {}, {}, {"<unk>", "▁up", "\n"}));
    w.set("types", array_of(GgufValueType::i32, {2, 1, 6}));
    w.set("scores", array_of(GgufValueType::f32, {}, {0.0, -1.5, 3.25}));
    w.add("tensor.alpha", GgmlType::F32, {64, 2}, [&](uint8_t* dst) { std::memcpy(dst, values.data(), 128 * 4); });
    w.add("tensor.beta", GgmlType::F16, {64}, [&](uint8_t* dst) { interp::convert_from_f32(interp::DType::F16, values.data(), dst, 64); });
    w.add("tensor.gamma", GgmlType::BF16, {32, 2}, [&](uint8_t* dst) { interp::convert_from_f32(interp::DType::BF16, values.data(), dst, 64); });
    w.add("tensor.delta", GgmlType::Q8_0, {64, 2}, [&](uint8_t* dst) { interp::convert_from_f32(interp::DType::Q8_0, values.data(), dst, 128); });
    return w;
}

std::string bytes_of(const test::fs::path& p) { return test::read_file(p); }

// The error GgufFile gives for `bytes`, or "". When there is one, `interp inspect` on the file
// must give it too, as its one line on stderr, and exit 1.
std::string error_for(const test::TempDir& dir, const std::string& bytes) {
    const auto p = dir / "bad.gguf";
    test::write_file(p, bytes);
    const std::string e = test::error_of([&] { GgufFile f(p.string()); });
    if (!e.empty()) {
        const auto r = test::run_interp("inspect " + test::quote(p.string()));
        CHECK(r.status == 1);
        CHECK(test::line_count(r.err) == 1);
        CHECK(r.err.find(e) != std::string::npos);
    }
    return e;
}

template <typename T>
void put(std::string& bytes, size_t at, T v) {
    std::memcpy(bytes.data() + at, &v, sizeof v);
}

// Where a tensor's info starts after its name (its dimension count).
size_t after_name(const std::string& bytes, const std::string& name) {
    const size_t at = bytes.find(name);
    REQUIRE(at != std::string::npos);
    return at + name.size();
}

}  // namespace

TEST_CASE("gguf: a written file reads back — metadata of every kind, and F32, F16, BF16 and Q8_0 tensors at the alignment") {
    test::TempDir dir;
    const std::vector<float> values = random_floats(128, 1);
    const auto path = dir / "a.gguf";
    small_writer(values).write(path.string());
    const GgufFile f(path.string());
    CHECK(f.version() == 3);
    CHECK(f.alignment() == 32);
    CHECK(f.string("general.architecture") == "llama");
    CHECK(f.integer("llama.block_count") == 2);
    CHECK(f.integer("answer") == -42);
    CHECK(f.number("llama.rope.freq_base") == 10000.5);
    CHECK(f.integer("flag") == 1);
    CHECK(f.find("tokens")->strings == std::vector<std::string>{"<unk>", "▁up", "\n"});
    CHECK(f.find("types")->ints == std::vector<int64_t>{2, 1, 6});
    CHECK(f.find("scores")->floats == std::vector<double>{0.0, -1.5, 3.25});
    CHECK(f.find("missing") == nullptr);
    CHECK(test::error_of([&] { (void)f.integer("general.architecture"); }).find("general.architecture is a string, not an integer") !=
          std::string::npos);
    REQUIRE(f.tensors().size() == 4);
    for (const auto& t : f.tensors()) CHECK(reinterpret_cast<uintptr_t>(t.data) % 32 == 0);
    const auto* alpha = f.tensor("tensor.alpha");
    REQUIRE(alpha != nullptr);
    CHECK(alpha->ne == std::vector<int64_t>{64, 2});
    std::vector<float> back(128);
    interp::gguf_dequantize(alpha->type, alpha->data, back.data(), 128);
    CHECK(back == values);
    const auto* beta = f.tensor("tensor.beta");
    interp::gguf_dequantize(beta->type, beta->data, back.data(), 64);
    for (int i = 0; i < 64; ++i) CHECK(back[i] == interp::f16_to_f32(interp::f32_to_f16(values[i])));
    const auto* delta = f.tensor("tensor.delta");
    CHECK(delta->nbytes == 4 * 34);
    interp::gguf_dequantize(delta->type, delta->data, back.data(), 128);
    for (int i = 0; i < 128; ++i) CHECK(back[i] == doctest::Approx(values[i]).epsilon(0.02).scale(1));
}

TEST_CASE("gguf: each fault llama.cpp refuses is one line naming the key or tensor, from the reader and from interp inspect (exit 1)") {
    test::TempDir dir;
    const std::vector<float> values = random_floats(128, 2);
    const auto good = dir / "good.gguf";
    small_writer(values).write(good.string());
    const std::string bytes = bytes_of(good);
    REQUIRE(error_for(dir, bytes).empty());

    CHECK(error_for(dir, bytes.substr(0, bytes.size() - 40)).find("tensor 'tensor.delta'") != std::string::npos);  // truncated data
    CHECK(error_for(dir, bytes.substr(0, 60)).find("key-value count 8 does not fit the file") != std::string::npos);
    for (size_t cut : {size_t{100}, size_t{200}, size_t{300}, size_t{400}}) {  // in the metadata and the tensor infos
        CAPTURE(cut);
        const std::string e = error_for(dir, bytes.substr(0, cut));
        CAPTURE(e);
        CHECK((e.find("truncated at byte") != std::string::npos || e.find("runs past the end of the file") != std::string::npos ||
               e.find("fit the file") != std::string::npos));
    }
    CHECK(error_for(dir, "GGML" + bytes.substr(4)).find("not a GGUF file") != std::string::npos);
    std::string b = bytes;
    put<uint32_t>(b, 4, 1);
    CHECK(error_for(dir, b).find("GGUF version 1 is not supported") != std::string::npos);
    b = bytes;
    put<int64_t>(b, 16, int64_t{1} << 60);  // the key-value count
    CHECK(error_for(dir, b).find("key-value count 1152921504606846976 does not fit the file") != std::string::npos);
    b = bytes;
    put<int64_t>(b, 8, -1);  // the tensor count
    CHECK(error_for(dir, b).find("tensor count -1") != std::string::npos);

    // The second tensor's offset back to 0: overlapping the first.
    const size_t beta = after_name(bytes, "tensor.beta");  // u32 n_dims, i64 ne[0], u32 type, u64 offset
    b = bytes;
    put<uint64_t>(b, beta + 4 + 8 + 4, 0);
    CHECK(error_for(dir, b).find("tensor 'tensor.beta': offset 0, expected 512") != std::string::npos);
    // Past the end: the last tensor grown to more elements than the file holds.
    const size_t delta = after_name(bytes, "tensor.delta");
    b = bytes;
    put<int64_t>(b, delta + 4 + 8, 1000);
    CHECK(error_for(dir, b).find("tensor 'tensor.delta'") != std::string::npos);
    // An element count that overflows.
    b = bytes;
    put<int64_t>(b, delta + 4, int64_t{1} << 40);
    put<int64_t>(b, delta + 4 + 8, int64_t{1} << 40);
    CHECK(error_for(dir, b).find("tensor 'tensor.delta': its element count overflows") != std::string::npos);
    // An unknown ggml type, a row that is not whole blocks, too many dimensions.
    b = bytes;
    put<uint32_t>(b, beta + 4 + 8, 99);
    CHECK(error_for(dir, b).find("tensor 'tensor.beta': unknown ggml type 99") != std::string::npos);
    b = bytes;
    put<uint32_t>(b, beta + 4 + 8, static_cast<uint32_t>(GgmlType::Q4_K));
    CHECK(error_for(dir, b).find("tensor 'tensor.beta': a row of 64 elements is not whole Q4_K blocks of 256") != std::string::npos);
    b = bytes;
    put<uint32_t>(b, beta, 5);
    CHECK(error_for(dir, b).find("tensor 'tensor.beta': 5 dimensions") != std::string::npos);
    // A duplicate key and a duplicate tensor name (renamed in place, same lengths).
    b = bytes;
    b.replace(b.find("scores"), 6, "tokens");
    CHECK(error_for(dir, b).find("duplicate key 'tokens'") != std::string::npos);
    b = bytes;
    b.replace(b.find("tensor.gamma"), 12, "tensor.alpha");
    CHECK(error_for(dir, b).find("duplicate tensor 'tensor.alpha'") != std::string::npos);
    // An unknown value type, an array longer than the file.
    b = bytes;
    put<uint32_t>(b, b.find("answer") + 6, 13);
    CHECK(error_for(dir, b).find("answer: unknown value type 13") != std::string::npos);
    b = bytes;
    put<uint64_t>(b, b.find("scores") + 6 + 4 + 4, uint64_t{1} << 62);
    CHECK(error_for(dir, b).find("scores: an array of 4611686018427387904 elements runs past the end") != std::string::npos);

    // A name of 64 bytes.
    GgufWriter w;
    CHECK(test::error_of([&] { w.add(std::string(64, 'n'), GgmlType::F32, {1}, [](uint8_t*) {}); }).find("64 bytes") != std::string::npos);
    b = bytes;
    const std::string long_name(64, 'n');
    const size_t alpha_at = b.find("tensor.alpha");
    put<uint64_t>(b, alpha_at - 8, 64);
    b.replace(alpha_at, 12, long_name);
    CHECK(error_for(dir, b).find("a name of 64 bytes (llama.cpp takes at most 63)") != std::string::npos);
    // An alignment that is not a power of 2.
    GgufWriter aligned = small_writer(values);
    aligned.set_u32("general.alignment", 48);
    const auto odd = dir / "odd.gguf";
    aligned.write(odd.string());
    CHECK(test::error_of([&] { GgufFile f(odd.string()); }).find("general.alignment 48 is not a power of 2") != std::string::npos);
    // Every error is one line.
    b = bytes;
    put<uint32_t>(b, beta + 4 + 8, 99);
    CHECK(test::line_count(error_for(dir, b)) == 1);
}

TEST_CASE("gguf: Q8_0, Q4_K and Q6_K dequantise as llama.cpp's ggml does, bit for bit, and Q8_0 quantises to its bytes") {
    std::string why;
    const test::llamacpp::Ggml* g = test::llamacpp::ggml(why);
    if (!g) return test::skip("llama.cpp's libraries are not here: " + why);
    const int64_t n = 256 * 8;
    std::vector<float> x = random_floats(n, 3, 0.7f);
    x[5] = 0;  // a few special values
    x[300] = 40;
    std::fill(x.begin() + 512, x.begin() + 768, 0.0f);  // a block of zeros
    std::vector<float> ours(n), theirs(n);

    std::vector<uint8_t> q8(n / 32 * 34), q8_ggml(q8.size());
    interp::convert_from_f32(interp::DType::Q8_0, x.data(), q8.data(), n);
    g->quantize_row_q8_0_ref(x.data(), q8_ggml.data(), n);
    CHECK(q8 == q8_ggml);
    interp::gguf_dequantize(GgmlType::Q8_0, q8.data(), ours.data(), n);
    g->dequantize_row_q8_0(q8.data(), theirs.data(), n);
    CHECK(ours == theirs);

    std::vector<uint8_t> q4(n / 256 * 144);
    g->quantize_row_q4_K_ref(x.data(), q4.data(), n);
    interp::gguf_dequantize(GgmlType::Q4_K, q4.data(), ours.data(), n);
    g->dequantize_row_q4_K(q4.data(), theirs.data(), n);
    CHECK(ours == theirs);
    double err = 0;
    for (int64_t i = 0; i < n; ++i) err += std::fabs(ours[i] - x[i]) / n;
    CHECK(err < 0.1);  // a quantiser's error, not garbage

    std::vector<uint8_t> q6(n / 256 * 210);
    g->quantize_row_q6_K_ref(x.data(), q6.data(), n);
    interp::gguf_dequantize(GgmlType::Q6_K, q6.data(), ours.data(), n);
    g->dequantize_row_q6_K(q6.data(), theirs.data(), n);
    CHECK(ours == theirs);
}

TEST_CASE("gguf: interp's Q4_K and Q6_K quantisers err within 2% of ggml's reference quantisers, and ggml reads their blocks") {
    std::string why;
    const test::llamacpp::Ggml* g = test::llamacpp::ggml(why);
    if (!g) return test::skip("llama.cpp's libraries are not here: " + why);
    const int64_t n = 256 * 64;
    // Gaussian weights, then the same with outliers (one value in 200 ten times larger) and with a
    // positive offset (all of a block above 0), the cases the scales and Q4_K's min must cover.
    std::vector<float> plain = random_floats(n, 11, 0.02f), spiky = plain, shifted = plain;
    for (int64_t i = 0; i < n; i += 200) spiky[i] *= 10;
    for (int64_t i = 0; i < n; ++i) shifted[i] = std::fabs(shifted[i]) + 0.01f;
    // A sub-block of one positive value (every q the same: the offset is not determined by the fit).
    std::fill(shifted.begin() + 256, shifted.begin() + 288, 0.05f);
    const auto rms = [&](const std::vector<float>& x, const std::vector<float>& y) {
        double e = 0;
        for (int64_t i = 0; i < n; ++i) e += double(x[i] - y[i]) * (x[i] - y[i]);
        return std::sqrt(e / n);
    };
    struct Kind {
        interp::DType dtype;
        GgmlType ggml;
        void (*reference)(const float*, void*, int64_t);
        void (*dequantize)(const void*, float*, int64_t);
    };
    for (const Kind k : {Kind{interp::DType::Q4_K, GgmlType::Q4_K, g->quantize_row_q4_K_ref, g->dequantize_row_q4_K},
                         Kind{interp::DType::Q6_K, GgmlType::Q6_K, g->quantize_row_q6_K_ref, g->dequantize_row_q6_K}}) {
        for (const std::vector<float>* x : {&plain, &spiky, &shifted}) {
            CAPTURE(interp::dtype_name(k.dtype));
            std::vector<uint8_t> ours(interp::dtype_bytes(k.dtype, n)), theirs(ours.size());
            interp::convert_from_f32(k.dtype, x->data(), ours.data(), n);
            k.reference(x->data(), theirs.data(), n);
            std::vector<float> a(n), b(n), a_ggml(n);
            k.dequantize(ours.data(), a_ggml.data(), n);
            interp::gguf_dequantize(k.ggml, ours.data(), a.data(), n);
            CHECK(a == a_ggml);  // the bytes mean to ggml what they mean to interp
            k.dequantize(theirs.data(), b.data(), n);
            const double e_ours = rms(a, *x), e_ggml = rms(b, *x);
            MESSAGE(interp::dtype_name(k.dtype), ": rms error ", e_ours, " (ggml's reference quantiser: ", e_ggml, ")");
            CHECK(e_ours <= 1.02 * e_ggml);
            CHECK(e_ours > 0);
            if (x == &shifted) CHECK(std::fabs(a[270] - 0.05f) < 0.002f);
        }
    }
}
