#include "src/vision/openvla-vision.h"

#include <filesystem>
#include <utility>

#include "src/core/error.h"
#include "src/core/json-file.h"
#include "src/core/safetensors.h"
#include "src/core/threads.h"
#include "src/core/vec-math.h"  // gelu_erf

namespace interp::vision {

namespace {

// Heads of the timm ViT sizes whose head count is part of the name (timm's vision_transformer.py):
// the two OpenVLA ships and their common siblings.
int64_t timm_heads(const std::string& id) {
    const std::pair<const char*, int64_t> known[] = {
        {"vit_small_", 6}, {"vit_base_", 12}, {"vit_large_", 16}, {"vit_so400m_", 16},
    };
    for (const auto& [prefix, heads] : known)
        if (id.rfind(prefix, 0) == 0) return heads;
    return 0;
}

// Each tower's head count, from vision_heads or the timm ids, in the towers' order.
std::vector<int64_t> tower_heads(const nlohmann::json& config, const std::string& path) {
    std::vector<int64_t> heads(2, 0);
    if (auto it = config.find("vision_heads"); it != config.end()) {
        if (!it->is_array() || it->size() != 2)
            fail(path, ": vision_heads: expected two head counts (DINOv2-side tower, SigLIP-side tower)");
        for (size_t k = 0; k < 2; ++k) {
            if (!(*it)[k].is_number_integer() || (*it)[k].get<int64_t>() < 1)
                fail(path, ": vision_heads[", k, "]: expected a positive integer");
            heads[k] = (*it)[k].get<int64_t>();
        }
        return heads;
    }
    const auto ids = config.find("timm_model_ids");
    if (ids == config.end() || !ids->is_array() || ids->size() != 2)
        fail(path, ": no timm_model_ids with two entries (OpenVLA's fused backbone) and no vision_heads");
    for (size_t k = 0; k < 2; ++k) {
        const std::string id = (*ids)[k].is_string() ? (*ids)[k].get<std::string>() : "";
        heads[k] = timm_heads(id);
        if (heads[k] == 0)
            fail(path, ": timm_model_ids[", k, "] '", id, "': head count unknown for this tower; give vision_heads: [H0, H1]");
    }
    return heads;
}

int64_t image_side(const nlohmann::json& config, const std::string& path) {
    const auto it = config.find("image_sizes");
    if (it == config.end()) return 224;
    if (!it->is_array() || it->empty() || !(*it)[0].is_number_integer())
        fail(path, ": image_sizes: expected integers (224 for OpenVLA)");
    for (const auto& v : *it)
        if (!v.is_number_integer() || v.get<int64_t>() != (*it)[0].get<int64_t>())
            fail(path, ": image_sizes: towers of different image sizes are not supported");
    return (*it)[0].get<int64_t>();
}

}  // namespace

bool has_vision(const model::Checkpoint& ck) {
    return ck.other_tensor(std::string(kFeaturizer) + "patch_embed.proj.weight").has_value();
}

OpenVlaVision::OpenVlaVision(const model::Checkpoint& ck) {
    const std::string path = (std::filesystem::path(ck.dir()) / "config.json").string();
    const nlohmann::json config = json_read_file(path);
    if (config.contains("use_fused_vision_backbone") && config["use_fused_vision_backbone"] != true)
        fail(path, ": use_fused_vision_backbone is not true; only OpenVLA's fused DINOv2 + SigLIP backbone is supported");
    const std::vector<int64_t> heads = tower_heads(config, path);
    image_ = image_side(config, path);
    towers_.emplace_back(ck, kFeaturizer, heads[0], image_);
    towers_.emplace_back(ck, kFusedFeaturizer, heads[1], image_);
    if (towers_[0].shape().grid != towers_[1].shape().grid)
        fail(ck.dir(), ": the towers cut the image into different grids (", towers_[0].shape().grid, " and ",
             towers_[1].shape().grid, " patches per side)");

    d_model_ = ck.config().d_model;
    const int64_t fused = towers_[0].shape().width + towers_[1].shape().width;
    auto get = [&](const std::string& name, std::vector<int64_t> shape, const std::string& why) {
        const auto w = ck.other_tensor(name);
        if (!w) fail(ck.dir(), ": missing tensor '", name, "'");
        if (!shape.empty() && w->shape != shape)
            fail(w->file, ": tensor '", name, "': shape ", shape_string(w->shape), ", but ", why, " implies ", shape_string(shape));
        return *w;
    };
    fc1_ = get("projector.fc1.weight", {}, "");
    if (fc1_.shape.size() != 2 || fc1_.shape[1] != fused)
        fail(fc1_.file, ": tensor '", fc1_.name, "': expected [hidden, ", fused, "] (the towers' widths ",
             towers_[0].shape().width, " + ", towers_[1].shape().width, ")");
    const int64_t hidden = fc1_.rows();
    const std::string why = cat("towers of ", fused, " features, a projector of ", hidden, " and d_model ", d_model_);
    fc1_b_ = tensor_f32(get("projector.fc1.bias", {hidden}, why));
    fc2_ = get("projector.fc2.weight", {d_model_, hidden}, why);
    fc2_b_ = tensor_f32(get("projector.fc2.bias", {d_model_}, why));
    fc3_ = get("projector.fc3.weight", {d_model_, d_model_}, why);
    fc3_b_ = tensor_f32(get("projector.fc3.bias", {d_model_}, why));
}

double OpenVlaVision::projector_flops() const {
    const double n = static_cast<double>(patches());
    return 2.0 * n * static_cast<double>(fc1_.numel() + fc2_.numel() + fc3_.numel());
}

std::vector<std::string> OpenVlaVision::unused() const {
    std::vector<std::string> names = towers_[0].unused();
    names.insert(names.end(), towers_[1].unused().begin(), towers_[1].unused().end());
    return names;
}

std::vector<float> OpenVlaVision::features(const float* pixels, int threads, model::Activations activations) const {
    const int64_t n = patches(), w0 = towers_[0].shape().width, w1 = towers_[1].shape().width, plane = image_ * image_;
    const std::vector<float> a = towers_[0].forward(pixels, threads, activations);
    const std::vector<float> b = towers_[1].forward(pixels + 3 * plane, threads, activations);
    std::vector<float> out(n * (w0 + w1));
    for (int64_t p = 0; p < n; ++p) {
        std::copy_n(a.data() + p * w0, w0, out.data() + p * (w0 + w1));
        std::copy_n(b.data() + p * w1, w1, out.data() + p * (w0 + w1) + w0);
    }
    return out;
}

std::vector<float> OpenVlaVision::project(const std::vector<float>& features, int threads, model::Activations activations) const {
    const int64_t n = patches(), hidden = fc1_.rows();
    std::vector<float> h(n * hidden), g(n * d_model_), out(n * d_model_);
    // GELU over patches on threads (elementwise: the same bits on any thread count).
    const auto gelu = [&](std::vector<float>& v, int64_t width) {
        parallel_for(n, 16, threads, [&](int64_t p0, int64_t p1) { gelu_erf(v.data() + p0 * width, (p1 - p0) * width); });
    };
    linear_bias(fc1_, fc1_b_, features.data(), n, h.data(), threads, activations);
    gelu(h, hidden);
    linear_bias(fc2_, fc2_b_, h.data(), n, g.data(), threads, activations);
    gelu(g, d_model_);
    linear_bias(fc3_, fc3_b_, g.data(), n, out.data(), threads, activations);
    return out;
}

}  // namespace interp::vision
