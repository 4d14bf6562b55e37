// The projection against the independent numpy oracle (tests/interp/projection_oracle.py, which
// decodes the safetensors bytes itself), the planted neurons, and the kernel rules.
#include "interp/projection.h"

#include <algorithm>
#include <cstring>
#include <type_traits>

#include <doctest/doctest.h>

#include "helpers.h"
#include "interp/projection-cache.h"
#include "src/core/gemm-bf16.h"
#include "src/core/safetensors.h"

using namespace interp;
using namespace interp::model;

namespace {

// Writes the projection cache `params` ask for and checks it against the numpy oracle (sem stored
// as f16 is rounded to 11 bits, hence its looser tolerance).
void check_cache(const Checkpoint& ck, const test::fs::path& model, const test::fs::path& cache, ProjectionCacheParams params) {
    params.quiet = true;
    projection_cache_write(ck, cache.string(), params);
    test::check_projection_against_oracle(cache, model, params.store_sem == SemStorage::f16 ? 1e-3 : 1e-4);
}

}  // namespace

TEST_CASE("projection: caches of f32, bf16 and f16 checkpoints match an independent numpy oracle") {
    struct Shape {
        int64_t d_model, d_ff, heads, vocab;
        DType dtype;
        bool openvla;
    };
    const Shape shapes[] = {
        {32, 64, 4, 512, DType::F32, false},
        {64, 300, 4, 700, DType::BF16, true},   // d_ff and vocabulary not multiples of any block
        {48, 100, 2, 600, DType::F16, false},
    };
    for (const auto& s : shapes) {
        CAPTURE(std::string(dtype_name(s.dtype)));
        test::TempDir dir;
        SynthParams p = test::small_params();
        p.d_model = s.d_model;
        p.d_ff = s.d_ff;
        p.n_heads = s.heads;
        p.vocab = s.vocab;
        p.dtype = s.dtype;
        p.layout = s.openvla ? SynthLayout::openvla : SynthLayout::llama;
        p.plants = synth_parse_plants("up@1:7,down+left@0:3");
        test::synth(dir / "m", p);
        Checkpoint ck((dir / "m").string());
        ProjectionCacheParams plain;  // lm_head, no final norm, the default kernel (bf16 where it applies)
        plain.store_sem = SemStorage::f32;
        check_cache(ck, dir / "m", dir / "plain.safetensors", plain);
        ProjectionCacheParams other;  // every other option: final norm, embed_tokens, f32 path, k 7, one layer
        other.projection.final_norm = true;
        other.projection.unembed = Unembed::embed_tokens;
        other.projection.kernel = ProjectionKernel::f32;
        other.projection.k = 7;
        other.layer_begin = 1;
        other.store_sem = SemStorage::f16;
        check_cache(ck, dir / "m", dir / "other.safetensors", other);
    }
}

TEST_CASE("projection: the bf16 kernel and the f32 path on bf16 weights both match the numpy oracle") {
    if (!gemm_bf16_available()) return test::skip("this CPU lacks AVX512-BF16");
    test::TempDir dir;
    SynthParams p = test::small_params();
    p.d_model = 128;
    p.d_ff = 200;
    p.dtype = DType::BF16;
    p.vocab = 900;
    p.plants = synth_parse_plants("forward@0:199");
    test::synth(dir / "m", p);
    Checkpoint ck((dir / "m").string());
    CHECK(projection_kernel(ck, ProjectionOptions{}) == ProjectionKernel::bf16);
    for (ProjectionKernel kernel : {ProjectionKernel::bf16, ProjectionKernel::f32}) {
        CAPTURE(projection_kernel_name(kernel));
        ProjectionCacheParams params;
        params.projection.kernel = kernel;
        params.store_sem = SemStorage::f32;
        check_cache(ck, dir / "m", dir / (std::string(projection_kernel_name(kernel)) + ".safetensors"), params);
    }
}

TEST_CASE("projection: the numpy oracle notices a probability, a log-sum-exp or an id off in one row") {
    test::TempDir dir;
    SynthParams p = test::small_params();
    p.layers = 1;
    test::synth(dir / "m", p);
    Checkpoint ck((dir / "m").string());
    ProjectionCacheParams params;
    check_cache(ck, dir / "m", dir / "c.safetensors", params);
    const std::string good = test::read_file(dir / "c.safetensors");
    const SafetensorsHeader h = safetensors_parse(reinterpret_cast<const uint8_t*>(good.data()), good.size(), "c.safetensors");
    auto corrupt = [&](const char* tensor, int64_t element, auto change) {
        std::string bad = good;
        for (const auto& t : h.tensors)
            if (t.name == tensor) {
                char* at = bad.data() + h.data_start + t.begin + element * 4;
                if constexpr (std::is_same_v<decltype(change(0.0f)), float>) {
                    float v;
                    std::memcpy(&v, at, 4), v = change(v), std::memcpy(at, &v, 4);
                } else {
                    int32_t v;
                    std::memcpy(&v, at, 4), v = change(v), std::memcpy(at, &v, 4);
                }
            }
        test::write_file(dir / "bad.safetensors", bad);
        return test::projection_oracle(dir / "bad.safetensors", dir / "m").at("worst");
    };
    CHECK(corrupt("topk_probs", 37, [](float v) { return v * 1.001f; })["prob_rel"].get<double>() > 1e-5);
    CHECK(corrupt("lse", 5, [](float v) { return v + 0.01f; })["lse_rel"].get<double>() > 1e-5);
    CHECK(corrupt("topk_ids", 20, [](int32_t v) { return (v + 1) % 512; })["prob_rel"].get<double>() > 1e-5);
}

TEST_CASE("projection: planted neurons rank their tokens first, polysemantic ones share the mass") {
    test::TempDir dir;
    SynthParams p = test::small_params();
    p.plants = synth_parse_plants("up@1:17,backward@0:63,up+lift@1:2");
    test::synth(dir / "m", p);
    Checkpoint ck((dir / "m").string());
    const auto& tok = ck.tokenizer();
    const LayerProjection l1 = project_layer(ck, 1, {});
    const LayerProjection l0 = project_layer(ck, 0, {});
    CHECK(l1.topk_ids[17 * 20] == *tok.find_word("up"));
    CHECK(l1.topk_probs[17 * 20] > 0.99f);
    CHECK(l0.topk_ids[63 * 20] == *tok.find_word("backward"));
    const std::vector<int32_t> pair = {l1.topk_ids[2 * 20], l1.topk_ids[2 * 20 + 1]};
    CHECK(std::count(pair.begin(), pair.end(), *tok.find_word("up")) == 1);
    CHECK(std::count(pair.begin(), pair.end(), *tok.find_word("lift")) == 1);
    CHECK(l1.topk_probs[2 * 20] + l1.topk_probs[2 * 20 + 1] > 0.8f);
    CHECK(l1.topk_probs[5 * 20] < 0.1f);  // an unplanted neuron spreads its mass
}

TEST_CASE("projection: an explicit bf16 kernel on f32 weights is refused") {
    test::TempDir dir;
    test::synth(dir / "m", test::small_params());
    Checkpoint ck((dir / "m").string());
    ProjectionOptions o;
    o.kernel = ProjectionKernel::bf16;
    CHECK(test::error_of([&] { project_layer(ck, 0, o); }).find("--kernel bf16 needs BF16 or quantised weights") != std::string::npos);
    CHECK(projection_kernel(ck, ProjectionOptions{}) == ProjectionKernel::f32);
}

TEST_CASE("projection: a neuron's bottom tokens are the lowest of every logit of its value vector, lowest first") {
    test::TempDir dir;
    test::synth(dir / "m", test::small_params());
    const Checkpoint ck((dir / "m").string());
    const int64_t d = ck.config().d_model, V = ck.lm_head().rows();
    std::vector<float> v(d), row(d);
    ck.layer(1, LayerWeight::down_proj).column_to_f32(9, v.data());
    std::vector<std::pair<double, int32_t>> all;
    for (int64_t t = 0; t < V; ++t) {
        ck.lm_head().row_to_f32(t, row.data());
        double z = 0;
        for (int64_t i = 0; i < d; ++i) z += double(row[i]) * v[i];
        all.emplace_back(z, static_cast<int32_t>(t));
    }
    std::sort(all.begin(), all.end());
    const auto bottom = bottom_tokens(ck, 1, 9, 6, ProjectionOptions{});
    REQUIRE(bottom.size() == 6);
    for (size_t k = 0; k < bottom.size(); ++k) {
        CAPTURE(k);
        CHECK(bottom[k].first == all[k].second);
        CHECK(bottom[k].second == doctest::Approx(all[k].first).epsilon(1e-5));
    }
    CHECK(test::error_of([&] { bottom_tokens(ck, 1, 10000, 3, ProjectionOptions{}); }).find("is not in") != std::string::npos);
}
