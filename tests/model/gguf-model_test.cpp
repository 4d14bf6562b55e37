// A checkpoint as GGUF (model/gguf-model.h) through the binary: interp convert writes it, and
// inspect, forward, project and match read it as they read the folder — the same logits (f32 to
// 1e-5, f16 and q8_0 within their rounding), the same planted neurons; bad files are one line.
#include <doctest/doctest.h>

#include <cmath>
#include <cstring>
#include <map>

#include <nlohmann/json.hpp>

#include "helpers.h"
#include "interp/motion-fixture.h"
#include "llamacpp/llamacpp.h"
#include "vla/policy-fixture.h"
#include "src/core/gemm-bf16.h"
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

// Every tensor's name and bytes (the metadata, which records the run, left out).
std::map<std::string, std::string> tensor_bytes(const std::string& path) {
    const interp::SafetensorsFile f(path);
    std::map<std::string, std::string> out;
    for (const interp::TensorInfo& t : f.tensors()) out[t.name] = std::string(reinterpret_cast<const char*>(f.data(t)), t.end - t.begin);
    return out;
}

// (layer, index, matched token) of a candidates file's neurons, in order.
std::vector<std::tuple<int64_t, int64_t, std::string>> matched(const std::string& path) {
    const nlohmann::json c = nlohmann::json::parse(test::read_file(path));
    std::vector<std::tuple<int64_t, int64_t, std::string>> out;
    for (const auto& n : c["neurons"]) out.emplace_back(n["layer"], n["index"], n["matched_token"]);
    return out;
}

// llama.cpp's logits (every position) for `gguf` on `ids`, through tests/llamacpp/logits.cpp;
// `extra` adds a control vector file.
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

TEST_CASE("gguf model: project and match on a Q4_K_M GGUF find the planted neurons on both kernels, and report and ui take the file") {
    // The motion fixture's plants in a model whose rows are whole k-quant blocks.
    test::TempDir dir;
    interp::model::SynthParams p = test::fixture_params();
    p.d_model = p.d_ff = 256;
    p.plants = interp::model::synth_parse_plants("up@4:10,down@5:20,left@6:30,right@6:31,forward@7:40,backward@7:127,left+bowl@3:50");
    test::synth(dir / "m", p);
    const std::string gguf = (dir / "m.gguf").string();
    auto r = run_interp("convert " + quote((dir / "m").string()) + " --type q4_k_m --out " + quote(gguf));
    REQUIRE_MESSAGE(r.status == 0, r.err);
    CHECK(interp::GgufFile(gguf).tensor("blk.7.ffn_down.weight")->type == interp::GgmlType::Q6_K);
    CHECK(interp::GgufFile(gguf).tensor("blk.5.ffn_down.weight")->type == interp::GgmlType::Q4_K);
    std::vector<std::string> kernels = {"f32"};
    if (interp::gemm_bf16_available()) kernels.push_back("bf16");
    else MESSAGE("this CPU lacks AVX512-BF16: the bf16 kernel's half of this test does not run");
    for (const std::string& kernel : kernels) {
        CAPTURE(kernel);
        const std::string cache = (dir / ("c-" + kernel + ".safetensors")).string(), cand = (dir / ("cand-" + kernel + ".json")).string();
        r = run_interp("project -q " + quote(gguf) + " --kernel " + kernel + " --out " + quote(cache));
        REQUIRE_MESSAGE(r.status == 0, r.err);
        // The same bits on one thread: dequantising is per block, the kernels' sums fixed.
        r = run_interp("project -q " + quote(gguf) + " --kernel " + kernel + " --threads 1 --out " + quote(cache + ".one"));
        REQUIRE_MESSAGE(r.status == 0, r.err);
        CHECK(tensor_bytes(cache) == tensor_bytes(cache + ".one"));
        r = run_interp("match -q --cache " + quote(cache) + " --model " + quote(gguf) + " --concept motion --out " + quote(cand));
        REQUIRE_MESSAGE(r.status == 0, r.err);
        const auto found = matched(cand);
        for (const auto& planted : {std::tuple<int64_t, int64_t, std::string>{4, 10, "up"}, {5, 20, "down"}, {6, 30, "left"},
                                    {6, 31, "right"}, {7, 40, "forward"}, {7, 127, "backward"}}) {
            CAPTURE(std::get<2>(planted));
            CHECK(std::find(found.begin(), found.end(), planted) != found.end());
        }
    }
    // The report and the workbench take the GGUF as they take a folder.
    const std::string cache = (dir / "c-f32.safetensors").string(), cand = (dir / "cand-f32.json").string();
    r = run_interp("report --model " + quote(gguf) + " --cache " + quote(cache) + " --candidates " + quote(cand) + " --out " +
                   quote((dir / "report").string()));
    REQUIRE_MESSAGE(r.status == 0, r.err);
    // The planted up neuron's row: rank, layer 4, neuron 10, its word.
    CHECK(test::read_file(dir / "report" / "index.html").find("<td class=\"num\">4</td><td class=\"num\">10</td><td class=\"piece\">up</td>") !=
          std::string::npos);
    const std::string shot = (dir / "ui.png").string();
    r = run_interp("ui --headless --frames 2 --model " + quote(gguf) + " --cache " + quote(cache) + " --candidates " + quote(cand) +
                   " --screenshot " + quote(shot));
    REQUIRE_MESSAGE(r.status == 0, r.err);
    int width = 0, height = 0;
    CHECK(test::png_pixel_variance(shot, width, height) > 0);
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

TEST_CASE("gguf model: what interp's forward pass refuses is not converted, and a control vector needs a finite alpha and distinct neurons") {
    test::TempDir dir;
    test::synth(dir / "m", test::small_params());
    // A rope type interp does not compute: llama.cpp would get the plain model under this one's name.
    nlohmann::json config = nlohmann::json::parse(test::read_file((dir / "m" / "config.json").string()));
    config["rope_scaling"] = {{"rope_type", "yarn"}, {"factor", 4.0}};
    test::write_file(dir / "m" / "config.json", config.dump());
    const auto gguf = dir / "m.gguf";
    auto r = run_interp("convert " + quote((dir / "m").string()) + " --out " + quote(gguf.string()));
    CHECK(r.status == 1);
    CHECK(r.err.find("rope_type \"yarn\" is not computed by interp's forward pass") != std::string::npos);
    CHECK(r.err.find("; not converted") != std::string::npos);
    CHECK(test::line_count(r.err) == 1);
    CHECK_FALSE(test::fs::exists(gguf));

    test::synth(dir / "n", test::small_params());
    const std::string set = (dir / "set.json").string(), cvec = (dir / "steer.gguf").string();
    test::write_neuron_set(set, (dir / "n").string(), {{1, 5}, {1, 9}, {1, 5}});
    r = run_interp("export-cvector --set " + quote(set) + " --alpha 4 --out " + quote(cvec));
    CHECK(r.status == 1);
    CHECK(r.err == "interp: " + set + ": neuron 1:5 is listed twice\n");
    test::write_neuron_set(set, (dir / "n").string(), {{1, 5}, {1, 9}});
    for (const char* alpha : {"nan", "inf", "-1e39"}) {
        CAPTURE(alpha);
        r = run_interp("export-cvector --set " + quote(set) + " --alpha " + alpha + " --out " + quote(cvec));
        CHECK(r.status == 2);
        CHECK(r.err.find("is not a finite number") != std::string::npos);
    }
    CHECK_FALSE(test::fs::exists(cvec));
}

TEST_CASE("gguf model: inspect --json of a GGUF counts no tensors beyond the LLaMA's") {
    test::TempDir dir;
    test::synth(dir / "m", test::small_params());
    const std::string gguf = (dir / "m.gguf").string();
    auto r = run_interp("convert -q " + quote((dir / "m").string()) + " --out " + quote(gguf));
    REQUIRE_MESSAGE(r.status == 0, r.err);
    r = run_interp("inspect --json " + quote(gguf));
    REQUIRE_MESSAGE(r.status == 0, r.err);
    CHECK(nlohmann::json::parse(r.out)["other_tensors"] == 0);  // was the file's tensors less the LLaMA's views: negative
}

namespace {

// Runs `interp forward` on `model` and returns its logits.
std::vector<float> interp_logits(const std::string& model, const std::string& ids, const test::fs::path& out) {
    const auto r = run_interp("forward " + quote(model) + " --ids " + ids + " --out " + quote(out.string()));
    REQUIRE_MESSAGE(r.status == 0, r.err);
    return logits_of(out.string());
}

// A model whose rows are whole k-quant blocks (256), with grouped-query attention, in `dtype`.
interp::model::SynthParams kquant_params(interp::DType dtype) {
    interp::model::SynthParams p = test::small_params();
    p.d_model = 256;
    p.d_ff = 512;
    p.n_kv_heads = 2;
    p.dtype = dtype;
    return p;
}

}  // namespace

TEST_CASE("gguf model: llama.cpp itself loads what interp convert writes — interp reads each type to 1e-4 of llama.cpp's arithmetic") {
    std::string why;
    const std::string libs = test::llamacpp::libraries(why);
    if (libs.empty()) return test::skip("llama.cpp's libraries are not here: " + why);
    test::TempDir dir;
    const std::string ids = "1,17,300,45,99,7,256,3";
    const auto convert = [&](const std::string& from, const std::string& type, const std::string& name) {
        const std::string gguf = (dir / name).string();
        const auto r = run_interp("convert " + quote(from) + " --type " + type + " --out " + quote(gguf));
        REQUIRE_MESSAGE(r.status == 0, r.err);
        return gguf;
    };
    // Each type is checked twice. (1) interp on the file against llama.cpp on an F32 file of the
    // same numbers (for f16 and bf16 the folder holds them; for the quants, interp convert
    // dequantises the file, itself checked bit for bit against ggml in tests/core/gguf_test.cpp):
    // the same model computed in f32 by both, to 1e-4. (2) interp against llama.cpp on the file
    // itself, where llama.cpp's CPU kernels round each product's activations to the weight's type
    // (f16, bf16) or to 8-bit blocks (Q8_0, Q8_K for the k-quants): the tolerance is that rounding,
    // as measured here (f16 4.5e-4, bf16 3.3e-3, q8_0 1.3e-2, q6_k 1.9e-2, q4_k_m 2.4e-2), with a margin.
    struct Case {
        std::string type;
        interp::DType folder;
        double own_tolerance;
    };
    for (const Case& c : {Case{"f32", interp::DType::F32, 1e-4}, Case{"f16", interp::DType::F16, 2e-3}, Case{"bf16", interp::DType::BF16, 1e-2},
                          Case{"q8_0", interp::DType::F32, 4e-2}, Case{"q6_k", interp::DType::F32, 6e-2}, Case{"q4_k_m", interp::DType::F32, 8e-2}}) {
        CAPTURE(c.type);
        const std::string folder = (dir / ("m-" + c.type)).string();
        test::synth(folder, kquant_params(c.folder));
        const std::string gguf = convert(folder, c.type, c.type + ".gguf");
        const std::string same = c.folder == interp::DType::F32 && c.type != "f32" ? convert(gguf, "f32", c.type + "-as-f32.gguf")
                                                                                     : convert(folder, "f32", c.type + "-as-f32.gguf");
        const std::vector<float> ours = interp_logits(gguf, ids, dir / (c.type + ".safetensors"));
        const double e_same = relative(llamacpp_logits(libs, same, ids, dir / (c.type + "-f32.llama")), ours);
        const double e_own = relative(llamacpp_logits(libs, gguf, ids, dir / (c.type + ".llama")), ours);
        MESSAGE(c.type, ": max |difference| / max |logit| against llama.cpp on the same numbers in f32 ", e_same, ", on the file itself ", e_own);
        CHECK(e_same < 1e-4);
        CHECK(e_own < c.own_tolerance);
    }
    // The k-quant file holds both k-quants, as llama.cpp's Q4_K_M does.
    const interp::GgufFile q(dir / "q4_k_m.gguf");
    CHECK(q.tensor("blk.0.ffn_down.weight")->type == interp::GgmlType::Q4_K);
    CHECK(q.tensor("blk.1.ffn_down.weight")->type == interp::GgmlType::Q6_K);
    CHECK(q.tensor("output.weight")->type == interp::GgmlType::Q6_K);
    CHECK(q.integer("general.file_type") == 15);
}

TEST_CASE("gguf model: llama 3 rope scaling goes into rope_freqs.weight, and llama.cpp and interp rotate by it as transformers does") {
    std::string why;
    const std::string libs = test::llamacpp::libraries(why);
    if (libs.empty()) return test::skip("llama.cpp's libraries are not here: " + why);
    test::TempDir dir;
    interp::model::SynthParams p = kquant_params(interp::DType::F32);
    test::synth(dir / "plain", p);
    test::synth(dir / "m", p);
    // The same weights with llama 3's scaling: wavelengths past 64 positions slowed 8 times, those
    // under 16 kept, the band between interpolated — all three cases on a 64-dimension head.
    nlohmann::json config = nlohmann::json::parse(test::read_file(dir / "m" / "config.json"));
    config["rope_scaling"] = {{"rope_type", "llama3"}, {"factor", 8.0}, {"low_freq_factor", 1.0}, {"high_freq_factor", 4.0},
                              {"original_max_position_embeddings", 64}};
    test::write_file(dir / "m" / "config.json", config.dump(2));
    std::string ids = "1";
    for (int i = 0; i < 47; ++i) ids.append(",").append(std::to_string(3 + (i * 37) % 500));  // not "," + s: GCC 12 -Wrestrict
    auto r = run_interp("convert " + quote((dir / "m").string()) + " --type f32 --out " + quote((dir / "m.gguf").string()));
    REQUIRE_MESSAGE(r.status == 0, r.err);
    const interp::GgufFile f(dir / "m.gguf");
    REQUIRE(f.tensor("rope_freqs.weight") != nullptr);
    const std::vector<float> folder = interp_logits((dir / "m").string(), ids, dir / "folder.safetensors");
    const std::vector<float> gguf = interp_logits((dir / "m.gguf").string(), ids, dir / "gguf.safetensors");
    const std::vector<float> llama = llamacpp_logits(libs, (dir / "m.gguf").string(), ids, dir / "m.llama");
    const std::vector<float> unscaled = interp_logits((dir / "plain").string(), ids, dir / "plain.safetensors");
    MESSAGE("llama 3 rope: interp's GGUF against its folder ", relative(folder, gguf), ", llama.cpp against interp ", relative(llama, gguf),
            ", the scaling's own effect ", relative(unscaled, folder));
    CHECK(relative(folder, gguf) < 1e-5);
    CHECK(relative(llama, gguf) < 1e-4);
    CHECK(relative(unscaled, folder) > 1e-2);  // the factors matter at these positions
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
    const std::string ids = "1,17,300,45,99";
    const std::string ours = (dir / "interp.safetensors").string(), plain = (dir / "plain.safetensors").string();
    const std::vector<float> b = llamacpp_logits(libs, gguf, ids, dir / "llama.f32", quote(cvec));  // read by ggml's own GGUF reader
    r = run_interp("forward " + quote(model) + " --ids " + ids + " --set " + quote(set) + " --mode add --alpha 4 --out " + quote(ours));
    REQUIRE_MESSAGE(r.status == 0, r.err);
    r = run_interp("forward " + quote(model) + " --ids " + ids + " --out " + quote(plain));
    REQUIRE_MESSAGE(r.status == 0, r.err);
    const std::vector<float> a = logits_of(ours), unsteered = logits_of(plain);
    const double e = relative(a, b), moved = relative(a, unsteered);
    MESSAGE("control vector: llama.cpp against interp --mode add ", e, "; the steering itself moves the logits by ", moved);
    CHECK(moved > 1000 * e);  // the steering is what is compared, not noise
    CHECK(e < 1e-5);
}
