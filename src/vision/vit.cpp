#include "src/vision/vit.h"

#include <algorithm>
#include <cmath>
#include <set>

#include <cblas.h>

#include "src/core/dtype.h"
#include "src/core/error.h"
#include "src/core/safetensors.h"
#include "src/core/threads.h"
#include "src/core/vec-math.h"
#include "src/model/engine.h"

namespace interp::vision {

namespace {

// Looks tensors up under one tower's prefix and remembers which were read.
class TowerTensors {
public:
    TowerTensors(const model::Checkpoint& ck, const std::string& prefix) : ck_(ck), prefix_(prefix) {}

    bool has(const std::string& name) const { return ck_.other_tensor(prefix_ + name).has_value(); }

    // The tensor, floating point and of `shape` (an empty shape takes any, and the caller checks).
    model::WeightView get(const std::string& name, const std::vector<int64_t>& shape, const std::string& why) {
        const std::string full = prefix_ + name;
        const auto w = ck_.other_tensor(full);
        if (!w) fail(ck_.dir(), ": missing tensor '", full, "'");
        if (!dtype_is_float_weight(w->dtype))
            fail(w->file, ": tensor '", full, "': dtype ", dtype_name(w->dtype), ", expected F32, F16 or BF16");
        if (!shape.empty() && w->shape != shape)
            fail(w->file, ": tensor '", full, "': shape ", shape_string(w->shape), ", but ", why, " implies ", shape_string(shape));
        read_.insert(full);
        return *w;
    }
    std::vector<float> vector(const std::string& name, int64_t n, const std::string& why) {
        return tensor_f32(get(name, {n}, why));
    }
    std::vector<std::string> unread() const {
        std::vector<std::string> names;
        for (const std::string& n : ck_.other_tensor_names())
            if (n.rfind(prefix_, 0) == 0 && !read_.count(n)) names.push_back(n);
        return names;
    }

private:
    const model::Checkpoint& ck_;
    std::string prefix_;
    std::set<std::string> read_;
};

}  // namespace

double VitShape::flops() const {
    const double T = static_cast<double>(tokens()), W = static_cast<double>(width), M = static_cast<double>(mlp);
    const double embed = 2.0 * static_cast<double>(patches()) * W * 3.0 * static_cast<double>(patch * patch);
    const double block = 2.0 * T * (3 * W * W + W * W + 2 * W * M) + 4.0 * T * T * W;
    return embed + static_cast<double>(read_block + 1) * block;
}

std::vector<float> tensor_f32(const model::WeightView& w) {
    std::vector<float> v(w.numel());
    convert_to_f32(w.dtype, w.data, v.data(), static_cast<int64_t>(v.size()));
    return v;
}

void linear_bias(const model::WeightView& W, const std::vector<float>& b, const float* x, int64_t T, float* y, int threads,
                 model::Activations activations) {
    model::linear(W, x, T, y, threads, activations);
    const int64_t out = W.rows();
    parallel_for(T, 16, threads, [&](int64_t t0, int64_t t1) {
        for (int64_t t = t0; t < t1; ++t)
            for (int64_t o = 0; o < out; ++o) y[t * out + o] += b[o];
    });
}

namespace {
// The sum of f(x[i]) for i < d, in double: 8 lanes the compiler keeps in one vector register, then
// added in a fixed order (the scalar loop it replaces was 2.4% of a bf16 DINOv2 profile).
template <typename F>
double lane_sum(const float* x, int64_t d, F f) {
    double lane[8] = {};
    int64_t i = 0;
    for (; i + 8 <= d; i += 8)
        for (int j = 0; j < 8; ++j) lane[j] += f(static_cast<double>(x[i + j]));
    double sum = ((lane[0] + lane[1]) + (lane[2] + lane[3])) + ((lane[4] + lane[5]) + (lane[6] + lane[7]));
    for (; i < d; ++i) sum += f(static_cast<double>(x[i]));
    return sum;
}
}  // namespace

void layer_norm(const float* x, int64_t rows, int64_t d, const float* weight, const float* bias, float* y) {
    for (int64_t r = 0; r < rows; ++r) {
        const float* xr = x + r * d;
        const double mean = lane_sum(xr, d, [](double v) { return v; }) / static_cast<double>(d);
        const double var = lane_sum(xr, d, [mean](double v) { return (v - mean) * (v - mean); }) / static_cast<double>(d);
        const double inv = 1.0 / std::sqrt(var + 1e-6);
        for (int64_t i = 0; i < d; ++i) y[r * d + i] = static_cast<float>((xr[i] - mean) * inv) * weight[i] + bias[i];
    }
}

VitTower::VitTower(const model::Checkpoint& ck, const std::string& prefix, int64_t heads, int64_t image) : prefix_(prefix) {
    TowerTensors t(ck, prefix);
    VitShape& s = shape_;
    const model::WeightView conv = t.get("patch_embed.proj.weight", {}, "");
    if (conv.shape.size() != 4 || conv.shape[1] != 3 || conv.shape[2] != conv.shape[3] || conv.shape[2] < 1)
        fail(conv.file, ": tensor '", conv.name, "': shape ", shape_string(conv.shape), ", expected [width, 3, patch, patch]");
    s.width = conv.shape[0];
    s.patch = conv.shape[2];
    s.image = image;
    if (image % s.patch != 0) fail(conv.file, ": tensor '", conv.name, "': patch ", s.patch, " does not divide the image side ", image);
    s.grid = image / s.patch;
    if (heads < 1 || s.width % heads != 0) fail(ck.dir(), ": tower '", prefix, "': ", heads, " heads do not divide its width ", s.width);
    s.heads = heads;
    patch_w_ = conv;
    patch_w_.shape = {s.width, 3 * s.patch * s.patch};
    const std::string conv_why = cat("patch_embed.proj.weight ", shape_string(conv.shape));
    patch_b_ = t.vector("patch_embed.proj.bias", s.width, conv_why);

    s.class_token = t.has("cls_token");
    if (s.class_token) prefix_rows_ = tensor_f32(t.get("cls_token", {1, 1, s.width}, conv_why));
    if (t.has("reg_token")) {
        const model::WeightView reg = t.get("reg_token", {}, "");
        if (reg.shape.size() != 3 || reg.shape[0] != 1 || reg.shape[2] != s.width)
            fail(reg.file, ": tensor '", reg.name, "': shape ", shape_string(reg.shape), ", expected [1, registers, ", s.width, "]");
        s.registers = reg.shape[1];
        const std::vector<float> r = tensor_f32(reg);
        prefix_rows_.insert(prefix_rows_.end(), r.begin(), r.end());
    }
    pos_ = tensor_f32(t.get("pos_embed", {1, s.patches(), s.width}, cat("a ", image, "-pixel image in patches of ", s.patch)));

    while (t.has(cat("blocks.", s.depth, ".norm1.weight"))) ++s.depth;
    if (s.depth < 2) fail(ck.dir(), ": tower '", prefix, "' has ", s.depth, " blocks (blocks.N.norm1.weight); OpenVLA reads the second-to-last, so it needs 2 or more");
    s.read_block = s.depth - 2;
    s.layer_scale = t.has("blocks.0.ls1.scale_factor");
    const model::WeightView fc1 = t.get("blocks.0.mlp.fc1.weight", {}, "");
    if (fc1.shape.size() != 2 || fc1.shape[1] != s.width)
        fail(fc1.file, ": tensor '", fc1.name, "': shape ", shape_string(fc1.shape), ", expected [mlp, ", s.width, "]");
    s.mlp = fc1.shape[0];

    const int64_t W = s.width, M = s.mlp;
    const std::string why = cat("width ", W, " and MLP width ", M);
    for (int64_t b = 0; b <= s.read_block; ++b) {
        const std::string p = cat("blocks.", b, ".");
        Block& k = blocks_.emplace_back();
        k.norm1_w = t.vector(p + "norm1.weight", W, why);
        k.norm1_b = t.vector(p + "norm1.bias", W, why);
        k.qkv = t.get(p + "attn.qkv.weight", {3 * W, W}, why);
        k.qkv_b = t.vector(p + "attn.qkv.bias", 3 * W, why);
        k.proj = t.get(p + "attn.proj.weight", {W, W}, why);
        k.proj_b = t.vector(p + "attn.proj.bias", W, why);
        k.norm2_w = t.vector(p + "norm2.weight", W, why);
        k.norm2_b = t.vector(p + "norm2.bias", W, why);
        k.fc1 = t.get(p + "mlp.fc1.weight", {M, W}, why);
        k.fc1_b = t.vector(p + "mlp.fc1.bias", M, why);
        k.fc2 = t.get(p + "mlp.fc2.weight", {W, M}, why);
        k.fc2_b = t.vector(p + "mlp.fc2.bias", W, why);
        k.ls1 = s.layer_scale ? t.vector(p + "ls1.scale_factor", W, why) : std::vector<float>(W, 1.0f);
        k.ls2 = s.layer_scale ? t.vector(p + "ls2.scale_factor", W, why) : std::vector<float>(W, 1.0f);
    }
    unused_ = t.unread();
}

std::vector<float> VitTower::forward(const float* pixels, int threads, model::Activations activations) const {
    const VitShape& s = shape_;
    const int64_t W = s.width, M = s.mlp, P = s.patch, S = s.image, N = s.patches(), T = s.tokens(), pre = s.prefix();
    const int64_t K = 3 * P * P, heads = s.heads, hd = W / heads;

    // Patches in row-major order, each as (channel, row, column), the convolution weight's order.
    std::vector<float> patches(N * K);
    for (int64_t n = 0; n < N; ++n) {
        const int64_t py = n / s.grid, px = n % s.grid;
        for (int64_t c = 0; c < 3; ++c)
            for (int64_t ky = 0; ky < P; ++ky)
                std::copy_n(pixels + c * S * S + (py * P + ky) * S + px * P, P, patches.data() + n * K + (c * P + ky) * P);
    }
    std::vector<float> x(T * W), h(T * W), qkv(T * 3 * W), attn(T * W), out(T * W), mlp(T * M);
    std::copy(prefix_rows_.begin(), prefix_rows_.end(), x.begin());
    linear_bias(patch_w_, patch_b_, patches.data(), N, x.data() + pre * W, threads, activations);
    for (int64_t i = 0; i < N * W; ++i) x[pre * W + i] += pos_[i];

    const float scale = static_cast<float>(1.0 / std::sqrt(static_cast<double>(hd)));
    // Every step runs on our threads over fixed ranges (tokens, heads), so the bits do not depend
    // on the thread count, and OpenBLAS runs single-threaded inside them: no thread of its waits
    // (spinning) while ours work.
    auto add_scaled = [&](const std::vector<float>& ls) {
        parallel_for(T, 16, threads, [&](int64_t t0, int64_t t1) {
            for (int64_t t = t0; t < t1; ++t)
                for (int64_t i = 0; i < W; ++i) x[t * W + i] += ls[i] * out[t * W + i];
        });
    };
    auto norm = [&](const std::vector<float>& weight, const std::vector<float>& bias) {
        parallel_for(T, 16, threads, [&](int64_t t0, int64_t t1) {
            layer_norm(x.data() + t0 * W, t1 - t0, W, weight.data(), bias.data(), h.data() + t0 * W);
        });
    };
    for (const Block& b : blocks_) {
        norm(b.norm1_w, b.norm1_b);
        linear_bias(b.qkv, b.qkv_b, h.data(), T, qkv.data(), threads, activations);
        // Per head, as two matrix products with a softmax between, a head per task.
        openblas_set_num_threads(1);
        parallel_for(heads, 1, threads, [&](int64_t h0, int64_t h1) {
            thread_local std::vector<float> scores;
            scores.resize(T * T);
            for (int64_t head = h0; head < h1; ++head) {
                const float* q = qkv.data() + head * hd;
                cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasTrans, static_cast<int>(T), static_cast<int>(T), static_cast<int>(hd), scale,
                            q, static_cast<int>(3 * W), q + W, static_cast<int>(3 * W), 0.0f, scores.data(), static_cast<int>(T));
                for (int64_t t = 0; t < T; ++t) {
                    float* row = scores.data() + t * T;
                    const float m = *std::max_element(row, row + T);
                    const double sum = exp_shifted(row, T, m);
                    const float inv = static_cast<float>(1.0 / sum);
                    for (int64_t u = 0; u < T; ++u) row[u] *= inv;
                }
                cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasNoTrans, static_cast<int>(T), static_cast<int>(hd), static_cast<int>(T),
                            1.0f, scores.data(), static_cast<int>(T), q + 2 * W, static_cast<int>(3 * W), 0.0f,
                            attn.data() + head * hd, static_cast<int>(W));
            }
        });
        linear_bias(b.proj, b.proj_b, attn.data(), T, out.data(), threads, activations);
        add_scaled(b.ls1);
        norm(b.norm2_w, b.norm2_b);
        linear_bias(b.fc1, b.fc1_b, h.data(), T, mlp.data(), threads, activations);
        parallel_for(T, 16, threads, [&](int64_t b0, int64_t b1) { gelu_erf(mlp.data() + b0 * M, (b1 - b0) * M); });
        linear_bias(b.fc2, b.fc2_b, mlp.data(), T, out.data(), threads, activations);
        add_scaled(b.ls2);
    }
    return std::vector<float>(x.begin() + pre * W, x.end());
}

}  // namespace interp::vision
