// OpenVLA's image path against an independent float64 torch computation
// (tests/vision/reference_vision.py) on synthetic OpenVLA-layout checkpoints, and Pillow's resize
// against ours, byte for byte.
#include <doctest/doctest.h>

#include <cmath>
#include <cstring>
#include <random>

#include <nlohmann/json.hpp>

#include "helpers.h"
#include "src/core/gemm-bf16.h"
#include "src/core/png.h"
#include "src/model/checkpoint.h"
#include "src/model/synth.h"
#include "src/vision/image.h"
#include "src/vision/openvla-vision.h"

using namespace interp;
using namespace interp::vision;

namespace {

model::SynthParams openvla_params(DType dtype) {
    model::SynthParams p = test::small_params();
    p.layout = model::SynthLayout::openvla;
    p.dtype = dtype;
    return p;
}

std::vector<float> random_pixels(int64_t side, uint64_t seed) {
    std::mt19937_64 rng(seed);
    std::normal_distribution<float> g(0.0f, 1.0f);
    std::vector<float> v(6 * side * side);
    for (float& x : v) x = g(rng);
    return v;
}

// The reference's features then projected rows, for `variant` ("" for the faithful one).
std::vector<double> reference(const test::fs::path& model, const std::vector<float>& pixels, const test::TempDir& dir,
                              const std::string& variant = "") {
    const auto in = dir / "pixels.f32", out = dir / "reference.f64";
    test::write_file(in, std::string(reinterpret_cast<const char*>(pixels.data()), pixels.size() * sizeof(float)));
    const auto r = test::run(std::string(INTERP_PYTHON) + " " + test::quote(INTERP_TESTS_DIR "/vision/reference_vision.py") + " " +
                             test::quote(model.string()) + " " + test::quote(in.string()) + " " + test::quote(out.string()) + " " + variant);
    REQUIRE_MESSAGE(r.status == 0, r.err);
    const std::string bytes = test::read_file(out);
    std::vector<double> v(bytes.size() / 8);
    std::memcpy(v.data(), bytes.data(), bytes.size());
    return v;
}

// The largest error of any row of `got` (rows × cols) against `want` from `offset`, relative to
// that row's largest |want|.
double worst_row_error(const std::vector<float>& got, const std::vector<double>& want, size_t offset, int64_t cols) {
    double worst = 0;
    for (size_t r = 0; r * cols < got.size(); ++r) {
        double err = 0, scale = 0;
        for (int64_t c = 0; c < cols; ++c) {
            err = std::max(err, std::abs(got[r * cols + c] - want[offset + r * cols + c]));
            scale = std::max(scale, std::abs(want[offset + r * cols + c]));
        }
        worst = std::max(worst, err / scale);
    }
    return worst;
}

}  // namespace

TEST_CASE("vision: towers and projector match an independent torch computation, and each feature matters") {
    for (const DType dtype : {DType::F32, DType::BF16}) {
        CAPTURE(dtype_name(dtype));
        test::TempDir dir;
        const auto model = dir / "openvla";
        test::synth(model, openvla_params(dtype));
        const model::Checkpoint ck(model.string());
        const OpenVlaVision vision(ck);
        CHECK(vision.patches() == 256);
        CHECK(vision.featurizer().shape().registers == 4);
        CHECK(vision.featurizer().shape().class_token);
        CHECK(vision.featurizer().shape().layer_scale);
        CHECK_FALSE(vision.fused_featurizer().shape().class_token);
        CHECK(vision.featurizer().shape().read_block == 1);
        const std::vector<float> pixels = random_pixels(224, 7);
        const std::vector<float> features = vision.features(pixels.data(), 2);
        const std::vector<float> projected = vision.project(features, 2);
        const int64_t fused = vision.featurizer().shape().width + vision.fused_featurizer().shape().width;
        const std::vector<double> want = reference(model, pixels, dir);
        REQUIRE(want.size() == features.size() + projected.size());
        CHECK(worst_row_error(features, want, 0, fused) <= 1e-4);
        CHECK(worst_row_error(projected, want, features.size(), vision.width()) <= 1e-4);
        for (const char* variant : {"no-layerscale", "no-registers", "last-block", "siglip-first"}) {
            CAPTURE(variant);
            CHECK(worst_row_error(features, reference(model, pixels, dir, variant), 0, fused) > 1e-2);
        }
    }
}

TEST_CASE("vision: the towers and the projector give the same bits on 1, 2 and 3 threads, with weights wider than a product's slice") {
    // A tower of width 640 and MLP 1280: the products span several 512-row slices and 5 heads.
    model::SynthParams p = openvla_params(DType::BF16);
    p.towers = {{640, 2, 5, 1280, 4, true, true, ""}, {128, 2, 2, 256, 0, false, false, ""}};
    test::TempDir dir;
    test::synth(dir / "openvla", p);
    const model::Checkpoint ck((dir / "openvla").string());
    const OpenVlaVision vision(ck);
    const std::vector<float> pixels = random_pixels(224, 3);
    const std::vector<float> features = vision.features(pixels.data(), 1), projected = vision.project(features, 1);
    for (const int threads : {2, 3}) {
        CAPTURE(threads);
        const std::vector<float> f = vision.features(pixels.data(), threads);
        CHECK(std::memcmp(f.data(), features.data(), f.size() * sizeof(float)) == 0);
        const std::vector<float> q = vision.project(f, threads);
        CHECK(std::memcmp(q.data(), projected.data(), q.size() * sizeof(float)) == 0);
    }
}

TEST_CASE("vision: with bf16 activations the towers and projector stay near the float64 reference, further than f32's 1e-4, and give the same bits on 1, 2 and 3 threads") {
    if (!gemm_bf16_available()) return test::skip("this CPU lacks AVX512-BF16");
    test::TempDir dir;
    const auto model = dir / "openvla";
    test::synth(model, openvla_params(DType::BF16));
    const model::Checkpoint ck(model.string());
    const OpenVlaVision vision(ck);
    const std::vector<float> pixels = random_pixels(224, 11);
    const auto bf16 = model::Activations::bf16;
    const std::vector<float> features = vision.features(pixels.data(), 1, bf16), projected = vision.project(features, 1, bf16);
    const int64_t fused = vision.featurizer().shape().width + vision.fused_featurizer().shape().width;
    const std::vector<double> want = reference(model, pixels, dir);
    const double feature_error = worst_row_error(features, want, 0, fused);
    const double projected_error = worst_row_error(projected, want, features.size(), vision.width());
    MESSAGE("bf16 activations: features ", feature_error, ", projected ", projected_error, " of the row maximum");
    // Rounding each product's activations to bf16 (2^-9) costs about 5e-3 of the row maximum here
    // (1e-2 after the projector); the f32 path holds 1e-4, so an error above it shows the kernel ran.
    CHECK(feature_error > 1e-4);
    CHECK(feature_error <= 2e-2);
    CHECK(projected_error <= 4e-2);
    for (const int threads : {2, 3}) {
        CAPTURE(threads);
        const std::vector<float> f = vision.features(pixels.data(), threads, bf16);
        CHECK(std::memcmp(f.data(), features.data(), f.size() * sizeof(float)) == 0);
        const std::vector<float> q = vision.project(f, threads, bf16);
        CHECK(std::memcmp(q.data(), projected.data(), q.size() * sizeof(float)) == 0);
    }
}

TEST_CASE("vision: unused tensors are named, and a missing or mis-shaped tower tensor is one line naming it") {
    test::TempDir dir;
    const auto model = dir / "openvla";
    test::synth(model, openvla_params(DType::F32));
    {
        const model::Checkpoint ck(model.string());
        const std::vector<std::string> unused = OpenVlaVision(ck).unused();
        auto has = [&](const std::string& n) { return std::find(unused.begin(), unused.end(), n) != unused.end(); };
        CHECK(has("vision_backbone.featurizer.norm.weight"));
        CHECK(has("vision_backbone.featurizer.blocks.2.mlp.fc1.weight"));  // the last block
        CHECK(has("vision_backbone.fused_featurizer.attn_pool.latent"));
        CHECK_FALSE(has("vision_backbone.featurizer.blocks.1.mlp.fc1.weight"));
    }
    // Rename one tensor of the header (same length keeps every offset).
    const auto file = model / "model.safetensors";
    const std::string original = test::read_file(file);
    auto with_renamed = [&](const std::string& from, const std::string& to) {
        std::string bytes = original;
        const size_t at = bytes.find(from);
        REQUIRE(at != std::string::npos);
        REQUIRE(from.size() == to.size());
        bytes.replace(at, from.size(), to);
        test::write_file(file, bytes);
    };
    with_renamed("vision_backbone.featurizer.blocks.1.attn.qkv.weight", "vision_backbone.featurizer.blocks.1.attn.qkx.weight");
    CHECK_THROWS_WITH(OpenVlaVision(model::Checkpoint(model.string())),
                      (model.string() + ": missing tensor 'vision_backbone.featurizer.blocks.1.attn.qkv.weight'").c_str());

    // A mis-shaped one: the projector's fc3 claims [d, 2d] in the header (and its bytes fit).
    std::string bytes = original;
    uint64_t n = 0;
    std::memcpy(&n, bytes.data(), 8);
    nlohmann::json header = nlohmann::json::parse(bytes.substr(8, n));
    auto& fc3 = header["projector.fc3.weight"];
    const int64_t d = fc3["shape"][0];
    fc3["shape"] = {d / 2, 2 * d};
    std::string text = header.dump();
    text.resize(n, ' ');
    bytes.replace(8, n, text);
    test::write_file(file, bytes);
    CHECK_THROWS_WITH(OpenVlaVision(model::Checkpoint(model.string())),
                      doctest::Contains("tensor 'projector.fc3.weight': shape [16, 64], but "));
}

TEST_CASE("vision: the resize is Pillow's antialiased bicubic, byte for byte") {
    test::TempDir dir;
    std::mt19937 rng(3);
    for (const auto [w, h, ow, oh] : {std::array<int, 4>{256, 256, 224, 224}, {640, 480, 224, 224}, {100, 37, 224, 224}, {31, 300, 17, 224}}) {
        CAPTURE(w);
        CAPTURE(h);
        RgbImage image{w, h, std::vector<uint8_t>(static_cast<size_t>(w) * h * 3)};
        // Smooth gradients with noise and a sharp edge: ringing and clipping both show.
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x)
                for (int c = 0; c < 3; ++c)
                    image.rgb[(y * w + x) * 3 + c] = static_cast<uint8_t>(x > w / 2 && c == 1 ? 255 : (x * 7 + y * 3 * (c + 1) + rng() % 40) % 256);
        const auto png = dir / "in.png", out = dir / "pil.rgb";
        png_write(png.string(), w, h, image.rgb);
        const auto r = test::run(std::string(INTERP_PYTHON) + " -c " +
                                 test::quote("import sys; from PIL import Image; im = Image.open(sys.argv[1]).convert('RGB'); "
                                             "open(sys.argv[2], 'wb').write(im.resize((int(sys.argv[3]), int(sys.argv[4])), Image.BICUBIC).tobytes())") +
                                 " " + test::quote(png.string()) + " " + test::quote(out.string()) + " " + std::to_string(ow) + " " + std::to_string(oh));
        if (r.status != 0 && r.err.find("No module named 'PIL'") != std::string::npos)
            return test::skip("python3-pil is not installed: the resize was not compared with Pillow");
        REQUIRE_MESSAGE(r.status == 0, r.err);
        const RgbImage ours = resize_bicubic(png_read_rgb(png.string()), ow, oh);
        const std::string pil = test::read_file(out);
        REQUIRE(pil.size() == ours.rgb.size());
        int worst = 0;
        for (size_t i = 0; i < pil.size(); ++i) worst = std::max(worst, std::abs(int(uint8_t(pil[i])) - int(ours.rgb[i])));
        CHECK(worst == 0);
    }
}

TEST_CASE("vision: PNGs of grey, grey and alpha, RGB and RGBA read as RGB, and 16-bit and palette PNGs are refused in one line") {
    test::TempDir dir;
    const std::string script =
        "import sys; from PIL import Image; d = sys.argv[1]; im = Image.new('RGB', (5, 3)); "
        "im.putdata([(10 * i, 200 - 10 * i, 7 * i) for i in range(15)]); "
        "im.save(d + '/rgb.png'); im.convert('RGBA').save(d + '/rgba.png'); im.convert('L').save(d + '/grey.png'); "
        "im.convert('LA').save(d + '/la.png'); im.convert('P').save(d + '/palette.png'); "
        "import numpy; Image.fromarray(numpy.arange(15, dtype=numpy.uint16).reshape(3, 5) * 4000).save(d + '/grey16.png')";
    const auto r = test::run(std::string(INTERP_PYTHON) + " -c " + test::quote(script) + " " + test::quote(dir.path().string()));
    if (r.status != 0 && r.err.find("No module named 'PIL'") != std::string::npos)
        return test::skip("python3-pil is not installed: no PNGs of each kind to read");
    REQUIRE_MESSAGE(r.status == 0, r.err);
    const RgbImage rgb = png_read_rgb((dir / "rgb.png").string());
    CHECK(rgb.width == 5);
    CHECK(rgb.height == 3);
    CHECK(rgb.rgb[3 * 4 + 0] == 40);
    CHECK(rgb.rgb[3 * 4 + 1] == 160);
    CHECK(png_read_rgb((dir / "rgba.png").string()).rgb == rgb.rgb);
    const RgbImage grey = png_read_rgb((dir / "grey.png").string());
    CHECK(grey.rgb[0] == grey.rgb[1]);
    CHECK(grey.rgb[1] == grey.rgb[2]);
    CHECK(png_read_rgb((dir / "la.png").string()).rgb == grey.rgb);
    CHECK_THROWS_WITH(png_read_rgb((dir / "palette.png").string()), doctest::Contains("palette.png: a palette PNG; give 8-bit grey, RGB or RGBA"));
    CHECK_THROWS_WITH(png_read_rgb((dir / "grey16.png").string()), doctest::Contains("grey16.png: a 16-bit PNG; give 8-bit grey, RGB or RGBA"));
    test::write_file(dir / "not.png", "GIF89a and more bytes than the header of a PNG would need");
    CHECK_THROWS_WITH(png_read_rgb((dir / "not.png").string()), doctest::Contains("not.png: not a PNG file"));
}

TEST_CASE("vision: LIBERO's center crop samples the central square bilinearly, as TensorFlow's crop_and_resize") {
    const int W = 224, H = 224;
    RgbImage ramp{W, H, std::vector<uint8_t>(W * H * 3)};
    for (int64_t y = 0; y < H; ++y)
        for (int64_t x = 0; x < W; ++x)
            for (int c = 0; c < 3; ++c) ramp.rgb[(y * W + x) * 3 + c] = static_cast<uint8_t>(c == 0 ? x : c == 1 ? y : 200);
    // Area 1 is the whole image: every byte back as it was (x / 255 · 255.5 truncates to x).
    CHECK(center_crop(ramp, 1.0).rgb == ramp.rgb);
    // Bilinear sampling of a ramp is the ramp: output column x reads in_x = offset (W − 1) + x side.
    const RgbImage out = center_crop(ramp, 0.9);
    const double side = std::sqrt(0.9), offset = (1 - side) / 2;
    int worst = 0, changed = 0;
    for (int64_t y = 0; y < H; ++y)
        for (int64_t x = 0; x < W; ++x) {
            const double in_x = offset * (W - 1) + x * side, in_y = offset * (H - 1) + y * side;
            worst = std::max(worst, std::abs(out.rgb[(y * W + x) * 3] - static_cast<int>(in_x / 255.0 * 255.5)));
            worst = std::max(worst, std::abs(out.rgb[(y * W + x) * 3 + 1] - static_cast<int>(in_y / 255.0 * 255.5)));
            changed += out.rgb[(y * W + x) * 3 + 2] != 200;
        }
    CHECK(changed == 0);  // a constant stays itself
    CHECK(worst <= 1);  // f32 rounding at a truncation boundary
    CHECK(out.rgb[0] == static_cast<int>(offset * (W - 1) / 255.0 * 255.5));  // the corner reads the box's corner
    CHECK_THROWS_WITH(center_crop(ramp, 0.0), "center crop: area 0 is not in (0, 1]");
}
