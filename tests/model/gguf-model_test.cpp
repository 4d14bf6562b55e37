// A checkpoint as GGUF (model/gguf-model.h) through the binary: interp convert writes it, and
// inspect, forward, project and match read it as they read the folder — the same logits (f32 to
// 1e-5, f16 and q8_0 within their rounding), the same planted neurons; bad files are one line.
#include <doctest/doctest.h>

#include <cmath>
#include <cstring>

#include <nlohmann/json.hpp>

#include "helpers.h"
#include "interp/motion-fixture.h"
#include "llamacpp/llamacpp.h"
#include "vla/policy-fixture.h"
#include "src/core/gguf.h"
#include "src/core/safetensors.h"
#include "src/model/checkpoint.h"

using test::quote;
using test::run_interp;

namespace {

std::vector<float> logits_of(const std::string& path) {
    const interp::SafetensorsFile f(path);
    const interp::TensorInfo* t = f.find("logits");
    REQUIRE(t != nullptr);
    std::vector<float> v(t->numel());
    interp::convert_to_f32(t->dtype, f.data(*t), v.data(), v.size());
    return v;
}

// max |a - b| / max |a|
double relative(const std::vector<float>& a, const std::vector<float>& b) {
    REQUIRE(a.size() == b.size());
    double e = 0, m = 0;
    for (size_t i = 0; i < a.size(); ++i) e = std::max(e, double(std::fabs(a[i] - b[i]))), m = std::max(m, double(std::fabs(a[i])));
    return e / m;
}

// (layer, index, matched token) of a candidates file's neurons, in order.
std::vector<std::tuple<int64_t, int64_t, std::string>> matched(const std::string& path) {
    const nlohmann::json c = nlohmann::json::parse(test::read_file(path));
    std::vector<std::tuple<int64_t, int64_t, std::string>> out;
    for (const auto& n : c["neurons"]) out.emplace_back(n["layer"], n["index"], n["matched_token"]);
    return out;
}

// llama.cpp's logits (every position) for `gguf` on `ids`, through tests/llamacpp/logits.cpp;
// `extra` adds a control vector (its raw file and d_model).
std::vector<float> llamacpp_logits(const std::string& libs, const std::string& gguf, const std::string& ids, const test::fs::path& out,
                                   const std::string& extra = "") {
    const auto r = test::run(quote(INTERP_LLAMACPP_LOGITS) + " " + quote(libs) + " " + quote(gguf) + " " + ids + " " +
                             quote(out.string()) + " " + extra);
    REQUIRE_MESSAGE(r.status == 0, r.err.substr(r.err.size() > 2000 ? r.err.size() - 2000 : 0));
    const std::string bytes = test::read_file(out);
    std::vector<float> v(bytes.size() / sizeof(float));
    std::memcpy(v.data(), bytes.data(), v.size() * sizeof(float));
    return v;
}

}  // namespace

TEST_CASE("gguf model: convert, then forward on the .gguf gives the folder's logits — f32 to 1e-5, f16 and q8_0 within their rounding") {
    test::TempDir dir;
    interp::model::SynthParams p = test::small_params();
    p.dtype = interp::DType::F32;
    p.n_kv_heads = 2;  // grouped-query attention: k's rows permuted per kv head
    test::synth(dir / "m", p);
    const std::string ids = "--ids 1,17,300,45,99,7,256,3";
    auto r = run_interp("forward " + quote((dir / "m").string()) + " " + ids + " --out " + quote((dir / "ref.safetensors").string()));
    REQUIRE_MESSAGE(r.status == 0, r.err);
    const std::vector<float> ref = logits_of((dir / "ref.safetensors").string());
    for (const auto& [type, tolerance] : std::vector<std::pair<std::string, double>>{{"f32", 1e-5}, {"f16", 2e-3}, {"bf16", 2e-2}, {"q8_0", 3e-2}}) {
        CAPTURE(type);
        const std::string gguf = (dir / ("m-" + type + ".gguf")).string(), out = (dir / ("l-" + type + ".safetensors")).string();
        r = run_interp("convert " + quote((dir / "m").string()) + " --type " + type + " --out " + quote(gguf));
        REQUIRE_MESSAGE(r.status == 0, r.err);
        const interp::GgufFile f(gguf);
        CHECK(f.string("general.architecture") == "llama");
        CHECK(f.tensor("blk.1.ffn_down.weight") != nullptr);
        CHECK(f.string("interp.source_fingerprint") == interp::model::Checkpoint((dir / "m").string()).fingerprint());
        r = run_interp("forward " + quote(gguf) + " " + ids + " --out " + quote(out));
        REQUIRE_MESSAGE(r.status == 0, r.err);
        const double e = relative(ref, logits_of(out));
        CAPTURE(e);
        CHECK(e < tolerance);
    }
    r = run_interp("inspect " + quote((dir / "m-q8_0.gguf").string()));
    REQUIRE_MESSAGE(r.status == 0, r.err);
    CHECK(r.out.find("GGUF") != std::string::npos);
}

TEST_CASE("gguf model: project and match on the f16 and q8_0 GGUF find the planted neurons the folder's match finds") {
    test::MotionFixture f;
    auto r = run_interp("match -q --cache " + quote(f.cache.string()) + " --model " + quote(f.model.string()) + " --concept motion --out " +
                        quote((f.dir / "cand.json").string()));
    REQUIRE_MESSAGE(r.status == 0, r.err);
    const auto expected = matched((f.dir / "cand.json").string());
    REQUIRE(!expected.empty());
    for (const char* type : {"f16", "q8_0"}) {
        CAPTURE(type);
        const std::string gguf = (f.dir / (std::string("m-") + type + ".gguf")).string();
        const std::string cache = (f.dir / (std::string("c-") + type + ".safetensors")).string();
        const std::string cand = (f.dir / (std::string("cand-") + type + ".json")).string();
        r = run_interp("convert " + quote(f.model.string()) + " --type " + type + " --out " + quote(gguf));
        REQUIRE_MESSAGE(r.status == 0, r.err);
        r = run_interp("project -q " + quote(gguf) + " --out " + quote(cache));
        REQUIRE_MESSAGE(r.status == 0, r.err);
        r = run_interp("match -q --cache " + quote(cache) + " --model " + quote(gguf) + " --concept motion --out " + quote(cand));
        REQUIRE_MESSAGE(r.status == 0, r.err);
        const auto found = matched(cand);
        // A set made on the folder steers the GGUF converted from it (interp.source_fingerprint).
        if (std::string(type) == "q8_0") {
            const std::string set = (f.dir / "set.json").string();
            r = run_interp("filter " + quote((f.dir / "cand.json").string()) + " --auto --keep 4 --out " + quote(set));
            REQUIRE_MESSAGE(r.status == 0, r.err);
            r = run_interp("forward " + quote(gguf) + " --ids 1,5,9 --set " + quote(set) + " --alpha 5");
            CHECK_MESSAGE(r.status == 0, r.err);
            r = run_interp("forward " + quote(gguf) + " --ids 1,5,9 --set " + quote(set) + " --alpha 5 --out " + quote((f.dir / "g.safetensors").string()));
            REQUIRE_MESSAGE(r.status == 0, r.err);
            r = run_interp("forward " + quote(f.model.string()) + " --ids 1,5,9 --set " + quote(set) + " --alpha 5 --out " +
                           quote((f.dir / "s.safetensors").string()));
            REQUIRE_MESSAGE(r.status == 0, r.err);
            CHECK(relative(logits_of((f.dir / "s.safetensors").string()), logits_of((f.dir / "g.safetensors").string())) < 3e-2);
        }
        // The planted neurons, each nearest to its word, are the first six either way.
        for (const auto& planted : {std::tuple<int64_t, int64_t, std::string>{4, 10, "up"}, {5, 20, "down"}, {6, 30, "left"},
                                    {6, 31, "right"}, {7, 40, "forward"}, {7, 127, "backward"}}) {
            CAPTURE(std::get<2>(planted));
            CHECK(std::find(found.begin(), found.end(), planted) != found.end());
            CHECK(std::find(expected.begin(), expected.end(), planted) != expected.end());
        }
    }
}

TEST_CASE("gguf model: a file that is not llama, misses a tensor or a key, or is cut short is one line — exit 1, nothing written") {
    test::TempDir dir;
    test::synth(dir / "m", test::small_params());
    const std::string gguf = (dir / "m.gguf").string();
    auto r = run_interp("convert " + quote((dir / "m").string()) + " --type f16 --out " + quote(gguf));
    REQUIRE_MESSAGE(r.status == 0, r.err);
    const std::string bytes = test::read_file(gguf);
    const auto bad = dir / "bad.gguf";
    const auto run_on = [&](const std::string& b) {
        test::write_file(bad, b);
        return run_interp("inspect " + quote(bad.string()));
    };
    std::string b = bytes;
    b.replace(b.find("llama"), 5, "gemma");
    r = run_on(b);
    CHECK(r.status == 1);
    CHECK(r.err.find("general.architecture is 'gemma'") != std::string::npos);
    CHECK(test::line_count(r.err) == 1);
    b = bytes;
    b.replace(b.find("blk.1.ffn_up.weight"), 19, "blk.1.ffn_UP.weight");
    r = run_on(b);
    CHECK(r.status == 1);
    CHECK(r.err.find("missing tensor 'blk.1.ffn_up.weight'") != std::string::npos);
    b = bytes;
    b.replace(b.find("llama.feed_forward_length"), 25, "llama.feed_forward_lengtX");
    r = run_on(b);
    CHECK(r.status == 1);
    CHECK(r.err.find("no key 'llama.feed_forward_length'") != std::string::npos);
    // The container's own faults reach the command line the same way: truncated, an overlapping offset.
    r = run_on(bytes.substr(0, bytes.size() / 2));
    CHECK(r.status == 1);
    CHECK(r.err.find("bad.gguf: tensor '") != std::string::npos);
    CHECK(test::line_count(r.err) == 1);
    r = run_interp("project -q " + quote(bad.string()) + " --out " + quote((dir / "c.safetensors").string()));
    CHECK(r.status == 1);
    CHECK(test::line_count(r.err) == 1);
    CHECK_FALSE(test::fs::exists(dir / "c.safetensors"));
    r = run_interp("convert " + quote((dir / "m").string()) + " --out " + quote((dir / "x.bin").string()));
    CHECK(r.status == 1);
    CHECK(r.err.find("ending in .gguf") != std::string::npos);
    CHECK_FALSE(test::fs::exists(dir / "x.bin"));
}

TEST_CASE("gguf model: llama.cpp itself loads what interp convert writes and gives interp's logits") {
    std::string why;
    const std::string libs = test::llamacpp::libraries(why);
    if (libs.empty()) return test::skip("llama.cpp's libraries are not here: " + why);
    test::TempDir dir;
    interp::model::SynthParams p = test::small_params();
    p.dtype = interp::DType::F32;
    p.n_kv_heads = 2;
    test::synth(dir / "m", p);
    const std::string ids = "1,17,300,45,99,7,256,3";
    // llama.cpp's CPU kernels round the activations to the weights' type (f16) or to Q8 blocks
    // (q8_0) before each product; interp keeps them in f32: the tolerances are those roundings.
    for (const auto& [type, tolerance] : std::vector<std::pair<std::string, double>>{{"f32", 2e-4}, {"f16", 5e-3}, {"q8_0", 6e-2}}) {
        CAPTURE(type);
        const std::string gguf = (dir / ("m-" + type + ".gguf")).string();
        auto r = run_interp("convert " + quote((dir / "m").string()) + " --type " + type + " --out " + quote(gguf));
        REQUIRE_MESSAGE(r.status == 0, r.err);
        const std::string ours = (dir / ("interp-" + type + ".safetensors")).string();
        const std::vector<float> b = llamacpp_logits(libs, gguf, ids, dir / ("llama-" + type + ".f32"));
        r = run_interp("forward " + quote(gguf) + " --ids " + ids + " --out " + quote(ours));
        REQUIRE_MESSAGE(r.status == 0, r.err);
        const double e = relative(logits_of(ours), b);
        MESSAGE(type, ": llama.cpp's logits against interp's, max |difference| / max |logit| = ", e);
        CHECK(e < tolerance);
    }
}

TEST_CASE("gguf model: a set exported as a control vector steers llama.cpp as interp forward --mode add steers interp") {
    std::string why;
    const std::string libs = test::llamacpp::libraries(why);
    if (libs.empty()) return test::skip("llama.cpp's libraries are not here: " + why);
    test::TempDir dir;
    interp::model::SynthParams p = test::small_params();
    p.dtype = interp::DType::F32;
    p.plants = interp::model::synth_parse_plants("up@1:5,down@1:9,left@0:3");
    test::synth(dir / "m", p);
    const std::string model = (dir / "m").string(), gguf = (dir / "m.gguf").string(), set = (dir / "set.json").string();
    auto r = run_interp("convert " + quote(model) + " --type f32 --out " + quote(gguf));
    REQUIRE_MESSAGE(r.status == 0, r.err);
    // Layer 0's output is not steerable in llama.cpp: refused, nothing written.
    test::write_neuron_set(set, model, {{1, 5}, {1, 9}, {0, 3}});
    const std::string cvec = (dir / "steer.gguf").string();
    r = run_interp("export-cvector --set " + quote(set) + " --alpha 4 --out " + quote(cvec));
    CHECK(r.status == 1);
    CHECK(r.err.find("layer 0, whose output llama.cpp's control vectors cannot steer") != std::string::npos);
    CHECK_FALSE(test::fs::exists(cvec));
    test::write_neuron_set(set, model, {{1, 5}, {1, 9}});
    r = run_interp("export-cvector --set " + quote(set) + " --alpha 4 --out " + quote(cvec));
    REQUIRE_MESSAGE(r.status == 0, r.err);
    const interp::GgufFile f(cvec);
    CHECK(f.string("general.architecture") == "controlvector");
    CHECK(f.string("controlvector.model_hint") == "llama");
    REQUIRE(f.tensor("direction.1") != nullptr);
    CHECK(f.tensor("direction.0") == nullptr);
    // The directions as llama_set_adapter_cvec takes them: d_model floats per layer from layer 1.
    const int64_t d = p.d_model;
    std::vector<float> raw(d * (p.layers - 1), 0.0f);
    for (const auto& t : f.tensors()) {
        const int layer = std::stoi(t.name.substr(10));
        interp::gguf_dequantize(t.type, t.data, raw.data() + (layer - 1) * d, d);
    }
    const std::string raw_path = (dir / "cvec.f32").string();
    test::write_file(raw_path, std::string(reinterpret_cast<const char*>(raw.data()), raw.size() * 4));
    const std::string ids = "1,17,300,45,99";
    const std::string ours = (dir / "interp.safetensors").string(), plain = (dir / "plain.safetensors").string();
    const std::vector<float> b = llamacpp_logits(libs, gguf, ids, dir / "llama.f32", quote(raw_path) + " " + std::to_string(d));
    r = run_interp("forward " + quote(model) + " --ids " + ids + " --set " + quote(set) + " --mode add --alpha 4 --out " + quote(ours));
    REQUIRE_MESSAGE(r.status == 0, r.err);
    r = run_interp("forward " + quote(model) + " --ids " + ids + " --out " + quote(plain));
    REQUIRE_MESSAGE(r.status == 0, r.err);
    const std::vector<float> a = logits_of(ours), unsteered = logits_of(plain);
    const double e = relative(a, b), moved = relative(a, unsteered);
    MESSAGE("control vector: llama.cpp against interp --mode add ", e, "; the steering itself moves the logits by ", moved);
    CHECK(moved > 20 * e);  // the steering is what is compared, not noise
    CHECK(e < 2e-4);
}
