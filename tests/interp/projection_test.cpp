#include "interp/projection.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include <doctest/doctest.h>

#include "core/gemm-bf16.h"
#include "helpers.h"

using namespace interp;

namespace {

// The reference: one neuron at a time, in double precision, the obvious way.
struct Reference {
    std::vector<int32_t> ids;   // top-k
    std::vector<double> probs;  // of ids
    std::vector<double> all;    // every token's probability
    double lse = 0;
    std::vector<double> sem;
};

Reference reference(const Checkpoint& ck, int64_t layer, int64_t neuron, int k, bool final_norm, Unembed unembed) {
    const int64_t d = ck.config().d_model;
    const WeightView& w = unembed == Unembed::lm_head ? ck.lm_head() : ck.embed_tokens();
    std::vector<float> v(d), row(d), g(d);
    ck.layer(layer, LayerWeight::down_proj).column_to_f32(neuron, v.data());
    std::vector<double> x(v.begin(), v.end());
    if (final_norm) {
        convert_to_f32(ck.final_norm().dtype, ck.final_norm().data, g.data(), d);
        double ms = 0;
        for (double e : x) ms += e * e;
        const double scale = 1.0 / std::sqrt(ms / d + ck.config().rms_norm_eps);
        for (int64_t j = 0; j < d; ++j) x[j] = x[j] * scale * g[j];
    }
    Reference r;
    std::vector<double> z(w.rows());
    for (int64_t t = 0; t < w.rows(); ++t) {
        w.row_to_f32(t, row.data());
        z[t] = 0;
        for (int64_t j = 0; j < d; ++j) z[t] += double(row[j]) * x[j];
    }
    const double m = *std::max_element(z.begin(), z.end());
    double s = 0;
    for (double e : z) s += std::exp(e - m);
    r.lse = m + std::log(s);
    r.all.resize(z.size());
    for (size_t t = 0; t < z.size(); ++t) r.all[t] = std::exp(z[t] - r.lse);
    std::vector<int32_t> order(z.size());
    std::iota(order.begin(), order.end(), 0);
    std::stable_sort(order.begin(), order.end(), [&](int32_t a, int32_t b) { return z[a] > z[b]; });
    r.ids.assign(order.begin(), order.begin() + k);
    r.sem.assign(d, 0.0);
    for (int32_t id : r.ids) {
        r.probs.push_back(r.all[id]);
        ck.embed_tokens().row_to_f32(id, row.data());
        for (int64_t j = 0; j < d; ++j) r.sem[j] += r.all[id] * row[j];
    }
    return r;
}

// Compares the projection of every neuron of `layer` with the reference, within the tolerances
// the cache promises: top-k ids equal except between probabilities within 1e-6 of each other,
// probabilities within 1e-5 relative, sem and its norm within 1e-4 relative.
void check_layer(const Checkpoint& ck, int64_t layer, const ProjectionOptions& o) {
    const LayerProjection p = project_layer(ck, layer, o);
    const int k = static_cast<int>(p.k);
    const int64_t d = ck.config().d_model;
    int id_swaps = 0;
    for (int64_t i = 0; i < p.neurons; ++i) {
        const Reference r = reference(ck, layer, i, k, o.final_norm, o.unembed);
        CAPTURE(i);
        for (int j = 0; j < k; ++j) {
            const int32_t id = p.topk_ids[i * k + j];
            if (id != r.ids[j]) {
                ++id_swaps;
                REQUIRE(std::abs(r.all[id] - r.probs[j]) <= 1e-6);
            }
            const double prob = p.topk_probs[i * k + j];
            REQUIRE(std::abs(prob - r.all[id]) <= 1e-5 * r.all[id]);
        }
        REQUIRE(std::abs(p.lse[i] - r.lse) <= 1e-5 * std::max(1.0, std::abs(r.lse)));
        double norm2 = 0, diff2 = 0;
        for (int64_t j = 0; j < d; ++j) {
            norm2 += r.sem[j] * r.sem[j];
            if (!p.sem.empty()) diff2 += (p.sem[i * d + j] - r.sem[j]) * (p.sem[i * d + j] - r.sem[j]);
        }
        REQUIRE(std::abs(p.sem_norm[i] - std::sqrt(norm2)) <= 1e-4 * std::sqrt(norm2));
        if (!p.sem.empty()) REQUIRE(std::sqrt(diff2) <= 1e-4 * std::sqrt(norm2));
    }
    MESSAGE("layer ", layer, ": ", id_swaps, " top-k positions differ, all between near-ties");
}

}  // namespace

TEST_CASE("projection: f32 and bf16 checkpoints match a double-precision reference") {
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
        for (bool final_norm : {false, true}) {
            CAPTURE(final_norm);
            CAPTURE(std::string(dtype_name(s.dtype)));
            ProjectionOptions o;
            o.final_norm = final_norm;
            o.keep_sem = true;
            check_layer(ck, 1, o);
            o.kernel = ProjectionKernel::f32;
            o.unembed = Unembed::embed_tokens;
            check_layer(ck, 0, o);
        }
    }
}

TEST_CASE("projection: the bf16 kernel matches the reference and the f32 path on bf16 weights") {
    if (!gemm_bf16_available()) {
        MESSAGE("skipped: this CPU lacks AVX512-BF16");
        return;
    }
    test::TempDir dir;
    SynthParams p = test::small_params();
    p.d_model = 128;
    p.d_ff = 200;
    p.dtype = DType::BF16;
    p.vocab = 900;
    p.plants = synth_parse_plants("forward@0:199");
    test::synth(dir / "m", p);
    Checkpoint ck((dir / "m").string());
    ProjectionOptions o;
    o.kernel = ProjectionKernel::bf16;
    o.keep_sem = true;
    CHECK(projection_kernel(ck, ProjectionOptions{}) == ProjectionKernel::bf16);
    check_layer(ck, 0, o);
    o.kernel = ProjectionKernel::f32;
    const LayerProjection a = project_layer(ck, 1, o);
    o.kernel = ProjectionKernel::bf16;
    const LayerProjection b = project_layer(ck, 1, o);
    for (size_t i = 0; i < a.lse.size(); ++i) CHECK(std::abs(a.lse[i] - b.lse[i]) < 1e-5);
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
    CHECK(test::error_of([&] { project_layer(ck, 0, o); }).find("--kernel bf16 needs BF16 weights") != std::string::npos);
    CHECK(projection_kernel(ck, ProjectionOptions{}) == ProjectionKernel::f32);
}
