// OpenVLA acting on a frame (src/vla/openvla.h) on a synthetic OpenVLA-layout checkpoint: the
// language model's logits at every decoded position against the independent numpy forward pass
// (tests/model/reference_forward.py) fed the same rows (BOS, the projected patches, whose own
// parity tests/vision/openvla-vision_test.cpp checks, and the prompt), the 7 greedy tokens and the
// action they decode to; and `interp forward --image` end to end with its faults.
#include <doctest/doctest.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <thread>

#include <nlohmann/json.hpp>

#include "helpers.h"
#include "vla/policy-fixture.h"
#include "src/core/error.h"
#include "src/core/gemm-bf16.h"
#include "src/core/png.h"
#include "src/core/safetensors.h"
#include "src/core/threads.h"
#include "src/model/ffn-hook.h"
#include "src/model/synth.h"
#include "src/sim/camera.h"
#include "src/sim/rollout.h"
#include "src/sim/suite.h"
#include "src/vision/image.h"
#include "src/vla/openvla.h"

using namespace interp;
using test::quote;
using test::run_interp;

namespace {

model::SynthParams openvla_params() {
    model::SynthParams p = test::small_params();
    p.layout = model::SynthLayout::openvla;
    return p;
}

RgbImage test_image(int w, int h) {
    RgbImage im{w, h, std::vector<uint8_t>(static_cast<size_t>(w * h * 3))};
    for (int64_t y = 0; y < h; ++y)
        for (int64_t x = 0; x < w; ++x)
            for (int c = 0; c < 3; ++c) im.rgb[(y * w + x) * 3 + c] = static_cast<uint8_t>((x * (c + 1) + y * 2 + (x * y) % 17) % 256);
    return im;
}

}  // namespace

TEST_CASE("openvla: the action tokens and their logits match an independent forward pass over the same rows, with and without the hook") {
    test::TempDir dir;
    const auto model_dir = dir / "openvla";
    test::synth(model_dir, openvla_params());
    const vla::OpenVlaModel vla(model_dir.string(), 2);
    // The reference records these neurons at the last position; in the second case they are also replaced.
    const std::vector<std::pair<int64_t, int64_t>> watched = {{0, 3}, {1, 17}, {1, 63}};
    struct Case {
        RgbImage image;
        std::string instruction;
        bool hooked;
    };
    const Case cases[] = {{test_image(256, 256), "Open the Drawer", false}, {test_image(320, 240), "put the bowl on the plate", true}};
    for (const Case& c : cases) {
        CAPTURE(c.instruction);
        const RgbImage& image = c.image;
        std::string lowered = c.instruction;
        for (char& ch : lowered) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
        model::EngineState state = vla.engine().new_state();
        state.record_all = true;
        std::vector<model::NeuronId> ids;
        for (const auto& [l, i] : watched) ids.push_back({l, i});
        if (c.hooked) state.hook = model::ffn_hook_make(ids, model::HookMode::replace, 2.5f);
        const vla::OpenVlaStep step = vla.act(state, image, c.instruction, "");
        REQUIRE(step.tokens.size() == 7);
        const int64_t rows = vla.checkpoint().lm_head().rows(), d = vla.checkpoint().config().d_model;
        CHECK(step.prompt_positions == 1 + 256 + static_cast<int64_t>(vla.prompt_tokens(lowered).size()));
        CHECK(vla.prompt_tokens(c.instruction) == vla.prompt_tokens(lowered));  // lower-cased

        // The reference's inputs: BOS, the projected patches, the prompt, then the first six tokens.
        const std::vector<float> pixels = vision::openvla_preprocess(image, 224);
        const std::vector<float> patches = vla.vision().project(vla.vision().features(pixels.data(), 1), 1);
        nlohmann::json inputs = nlohmann::json::array({vla.checkpoint().tokenizer().bos_id()});
        for (int64_t p = 0; p < 256; ++p) inputs.push_back(std::vector<double>(patches.begin() + p * d, patches.begin() + (p + 1) * d));
        for (int64_t id : vla.prompt_tokens(lowered)) inputs.push_back(id);
        for (int k = 0; k < 6; ++k) inputs.push_back(step.tokens[k]);
        const auto request = dir / "request.json", out = dir / "logits.f64";
        nlohmann::json hook = {{"mode", c.hooked ? "replace" : "none"}, {"layers", nlohmann::json::array()}, {"neurons", nlohmann::json::array()}, {"alpha", nlohmann::json::array()}};
        for (const auto& [l, i] : watched) hook["layers"].push_back(l), hook["neurons"].push_back(i), hook["alpha"].push_back(2.5);
        test::write_file(request, nlohmann::json({{"inputs", inputs}, {"hook", hook}}).dump());
        const auto r = test::run(std::string(INTERP_PYTHON) + " " + quote(INTERP_TESTS_DIR "/model/reference_forward.py") + " " +
                                 quote(model_dir.string()) + " " + quote(request.string()) + " " + quote(out.string()));
        REQUIRE_MESSAGE(r.status == 0, r.err);
        const std::string bytes = test::read_file(out);
        std::vector<double> want(bytes.size() / 8);
        std::memcpy(want.data(), bytes.data(), bytes.size());
        const int64_t T = static_cast<int64_t>(want.size()) / rows;
        // Every position's activations were recorded: the last one's agree with the reference's.
        const int64_t f = vla.checkpoint().config().d_ff;
        const std::vector<double> recorded = nlohmann::json::parse(r.out)["recorded"].get<std::vector<double>>();
        REQUIRE(recorded.size() == watched.size());
        for (size_t n = 0; n < watched.size(); ++n) {
            const auto [l, i] = watched[n];
            REQUIRE(static_cast<int64_t>(state.activations[l].size()) == T * f);
            CHECK(state.activations[l][(T - 1) * f + i] == doctest::Approx(recorded[n]).epsilon(1e-4).scale(1.0));
        }
        for (int k = 0; k < 7; ++k) {
            CAPTURE(k);
            const double* row = want.data() + (T - 7 + k) * rows;
            double err = 0, scale = 0;
            for (int64_t v = 0; v < rows; ++v) {
                err = std::max(err, std::abs(step.action_logits[k * rows + v] - row[v]));
                scale = std::max(scale, std::abs(row[v]));
            }
            CHECK(err <= 1e-4 * scale);
            CHECK(std::max_element(row, row + rows) - row == step.tokens[k]);
        }
        // Bins and values as OpenVLA decodes them: V = the tokenizer's pieces, bin = clip(V - id - 1, 0, 254).
        const int64_t V = vla.checkpoint().tokenizer().size();
        const model::ActionStats stats = vla.stats("");
        for (int k = 0; k < 7; ++k) {
            CHECK(step.bins[k] == std::clamp<int64_t>(V - step.tokens[k] - 1, 0, 254));
            const double centre = -1.0 + (2.0 * step.bins[k] + 1.0) / 255.0;
            CHECK(step.normalized[k] == doctest::Approx(centre).epsilon(1e-12));
            const double want_action = stats.mask[k] ? 0.5 * (centre + 1) * (stats.q99[k] - stats.q01[k]) + stats.q01[k] : centre;
            CHECK(step.action[k] == doctest::Approx(want_action).epsilon(1e-12));
        }
    }
}

TEST_CASE("cli.forward: --image prints the action an OpenVLA checkpoint predicts, and refuses what it cannot use in one line") {
    test::TempDir dir;
    const auto model_dir = dir / "openvla", llama = dir / "llama";
    test::synth(model_dir, openvla_params());
    const auto png = dir / "frame.png", out = dir / "action.safetensors";
    const RgbImage image = test_image(256, 256);
    png_write(png.string(), 256, 256, image.rgb);
    const std::string base = "forward " + quote(model_dir.string()) + " --image " + quote(png.string()) + " --instruction 'open the drawer'";
    const auto r = run_interp(base + " --json --out " + quote(out.string()));
    REQUIRE_MESSAGE(r.status == 0, r.err);
    const auto j = nlohmann::json::parse(r.out);
    CHECK(j["action_tokens"].size() == 7);
    CHECK(j["action"].size() == 7);
    CHECK(j["unnorm_key"] == "synthetic");
    CHECK(test::fs::exists(out));
    // --record: every FFN activation at every position beside the action logits.
    const auto recorded = run_interp(base + " --record --out " + quote(out.string()));
    REQUIRE_MESSAGE(recorded.status == 0, recorded.err);
    const std::string bytes = test::read_file(out);
    uint64_t n = 0;
    std::memcpy(&n, bytes.data(), 8);
    const auto header = nlohmann::json::parse(bytes.substr(8, n));
    CHECK(header["activations"]["shape"] == nlohmann::json::array({2, j["positions"].get<int64_t>() + 6, 64}));
    CHECK(header["action_logits"]["shape"][0] == 7);
    const auto nowhere = run_interp(base + " --record");  // a usage error: nowhere to write them
    CHECK(nowhere.status == 2);
    CHECK(nowhere.err.find("--record: with --image writes every FFN activation to --out") != std::string::npos);
    // The same action as the library gives, on any thread count.
    const auto r1 = run_interp(base + " --json --threads 1");
    CHECK(nlohmann::json::parse(r1.out)["action_tokens"] == j["action_tokens"]);
    const auto text = run_interp(base);
    CHECK(text.status == 0);
    CHECK(text.out.find("gripper") != std::string::npos);

    const auto unknown = run_interp(base + " --unnorm-key bridge_orig");
    CHECK(unknown.status == 1);
    CHECK(unknown.err.find("norm_stats has no dataset 'bridge_orig' (it has synthetic)") != std::string::npos);
    CHECK(test::interp_lines(unknown.err) == 1);

    test::synth(llama, test::small_params());
    const auto plain = run_interp("forward " + quote(llama.string()) + " --image " + quote(png.string()) + " --instruction 'open the drawer'");
    CHECK(plain.status == 1);
    CHECK(plain.err.find(": no image path (no tensor 'vision_backbone.featurizer.patch_embed.proj.weight')") != std::string::npos);
    CHECK(test::interp_lines(plain.err) == 1);

    const auto inspect = run_interp("inspect " + quote(model_dir.string()) + " --json");
    REQUIRE(inspect.status == 0);
    const auto v = nlohmann::json::parse(inspect.out)["vision"];
    CHECK(v["patches"] == 256);
    CHECK(v["towers"][0]["registers"] == 4);
    CHECK(v["towers"][1]["class_token"] == false);
    CHECK(v["norm_stats"] == nlohmann::json::array({"synthetic"}));
}

TEST_CASE("openvla: an action becomes the simulator's command: deltas clipped and scaled, the gripper as LIBERO maps it") {
    const sim::Action a = vla::openvla_command({0.5, -2.0, 0.1, 0.3, 0.3, 0.3, 1.0});
    CHECK(a.dx == doctest::Approx(0.5 * vla::kOpenVlaMaxStep));
    CHECK(a.dy == doctest::Approx(-vla::kOpenVlaMaxStep));  // clipped to -1
    CHECK(a.dz == doctest::Approx(0.1 * vla::kOpenVlaMaxStep));
    CHECK(a.gripper == -1.0);  // OpenVLA's 1 is open; the simulator's -1 is open
    CHECK(vla::openvla_command({0, 0, 0, 0, 0, 0, 0.0}).gripper == 1.0);
    CHECK(vla::openvla_command({0, 0, 0, 0, 0, 0, 0.5}).gripper == 0.0);  // -sign(0), as numpy
    CHECK_THROWS_WITH(vla::openvla_command({0, 0, 0}), "openvla: an action of 3 dimensions, not 7");
}

TEST_CASE("openvla: an episode waits LIBERO's 10 steps with the gripper open before the model acts on the frame") {
    test::TempDir dir;
    const auto model_dir = dir / "openvla";
    test::synth(model_dir, openvla_params());
    const vla::OpenVlaModel vla(model_dir.string(), 2);
    // 0 threads is every core this process may use, as for the engine: the towers ran on one before.
    CHECK(vla::OpenVlaModel(model_dir.string(), 0).threads() == interp::available_cores());
    const sim::Suite suite = sim::Suite::named("goal");
    vla.check_suite(suite);
    sim::Env env(*suite.scene);
    sim::task_reset(suite.tasks.at(0), suite, env, 3);
    const std::unique_ptr<vla::PolicyRun> run = vla.start(suite.tasks.at(0).instruction);
    for (int step = 0; step < vla::kLiberoWaitSteps; ++step) {
        CAPTURE(step);
        const sim::Action a = run->act(env.observe(), env);
        CHECK(a.dx == 0);
        CHECK(a.dy == 0);
        CHECK(a.dz == 0);
        CHECK(a.gripper == -1.0);
        CHECK(run->state().position == 0);  // the model was not asked
        env.step(a);
    }
    // Then the model acts on the frame the scene's camera renders, as OpenVlaModel::act computes it.
    sim::Camera camera(*suite.scene, vla::kOpenVlaFrame, vla::kOpenVlaFrame);
    model::EngineState state = vla.engine().new_state();
    const vla::OpenVlaStep expected = vla.act(state, camera.render(env, "front"), suite.tasks.at(0).instruction, "");
    const sim::Action a = run->act(env.observe(), env);
    const sim::Action b = vla::openvla_command(expected.action);
    CHECK(run->state().position > 0);
    CHECK(a.dx == b.dx);
    CHECK(a.dy == b.dy);
    CHECK(a.dz == b.dz);
    CHECK(a.gripper == b.gripper);
}

TEST_CASE("openvla: sim and eval act with an OpenVLA checkpoint through MuJoCo renders and the hook, and the report renders the eval") {
    test::TempDir dir;
    const auto model_dir = dir / "openvla";
    test::synth(model_dir, openvla_params());
    const std::string policy = " --policy " + quote(model_dir.string());
    const auto sim = run_interp("sim" + policy + " --suite goal --task 0 --seeds 0-1 --json --threads 2 --unnorm-key synthetic");
    REQUIRE_MESSAGE(sim.status == 0, sim.err);
    const auto j = nlohmann::json::parse(sim.out);
    CHECK(j["policy"] == "learned");
    CHECK(j["episodes"] == 2);
    CHECK(j["tasks"][0]["mean_steps"].get<double>() > 0);
    CHECK(j["fingerprint"] == nlohmann::json::parse(run_interp("inspect " + quote(model_dir.string()) + " --json").out)["fingerprint"]);
    // One episode at a time, each forward pass on every core (dist::cores_per_unit): the same episodes.
    const auto serial = run_interp("sim" + policy + " --suite goal --task 0 --seeds 0-1 --json --threads 1 --unnorm-key synthetic");
    REQUIRE_MESSAGE(serial.status == 0, serial.err);
    CHECK(serial.out == sim.out);

    // Episodes un-normalise with a key the checkpoint has, or refuse before any episode runs.
    const auto bad_key = run_interp("sim" + policy + " --suite goal --task 0 --seeds 0 --unnorm-key bridge_orig");
    CHECK(bad_key.status == 1);
    CHECK(bad_key.err.find("norm_stats has no dataset 'bridge_orig' (it has synthetic)") != std::string::npos);
    CHECK(test::interp_lines(bad_key.err) == 1);
    const auto minivla_key = run_interp("sim --policy " + quote(INTERP_TESTS_DIR "/../models/minivla") + " --suite goal --task 0 --seeds 0 --unnorm-key synthetic");
    CHECK(minivla_key.status == 1);
    CHECK(minivla_key.err.find("--unnorm-key chooses an OpenVLA checkpoint's norm_stats") != std::string::npos);

    const auto set = (dir / "set.json").string(), eval = (dir / "eval.json").string();
    test::write_neuron_set(set, model_dir.string(), {{0, 5}, {1, 17}});
    const auto e = run_interp("eval" + policy + " --set " + quote(set) + " --concept height --controller static:5 --suite goal --task 0 "
                              "--seeds 0-1 -q --threads 2 --no-baseline --out " + quote(eval));
    REQUIRE_MESSAGE(e.status == 0, e.err);
    const auto file = nlohmann::json::parse(test::read_file(eval));
    CHECK(file["schema"] == "interp.eval/1");
    // The hook's effect was measured at every step through OpenVLA's unhooked probe.
    const auto& trace = file["episodes"][0]["trace"];
    CHECK(trace["hook_effect_m"].size() == trace["height_m"].size());
    const auto report = dir / "report";
    const auto r = run_interp("report --model " + quote(model_dir.string()) + " --set " + quote(set) + " --eval " + quote(eval) +
                              " --out " + quote(report.string()));
    REQUIRE_MESSAGE(r.status == 0, r.err);
    CHECK(test::fs::exists(report / "index.html"));
}

TEST_CASE("cli.attribute: an OpenVLA action token is attributed where it was chosen, to the logit forward chose it by, and zeroing agrees with forward's hook") {
    test::TempDir dir;
    const auto model_dir = dir / "openvla";
    test::synth(model_dir, openvla_params());
    const auto png = dir / "frame.png", logits_file = dir / "action.safetensors";
    png_write(png.string(), 256, 256, test_image(256, 256).rgb);
    const std::string frame = quote(model_dir.string()) + " --image " + quote(png.string()) + " --instruction 'open the drawer'";
    // forward's logits: action_logits[k] is the row token k was chosen from.
    const auto f = run_interp("forward " + frame + " --json --out " + quote(logits_file.string()));
    REQUIRE_MESSAGE(f.status == 0, f.err);
    const auto action = nlohmann::json::parse(f.out);
    const SafetensorsFile logits(logits_file.string());
    const TensorInfo* rows = logits.find("action_logits");
    REQUIRE(rows != nullptr);
    const int64_t vocab = rows->shape[1];
    const auto logit_of = [&](const SafetensorsFile& file, int k, int64_t token) {
        float v = 0;
        std::memcpy(&v, file.data(*file.find("action_logits")) + (k * vocab + token) * 4, 4);
        return v;
    };
    for (const int k : {0, 2, 6}) {
        CAPTURE(k);
        const auto out = dir / cat("a", k, ".json");  // not "a" + to_string(k): GCC 12 warns on it (-Wrestrict, a false positive)
        const auto a = run_interp("attribute " + frame + " --dimension " + vla::OpenVlaModel::dimension_name(k) +
                                  " --top 5 --ablate 2 --threads 2 --out " + quote(out.string()));
        REQUIRE_MESSAGE(a.status == 0, a.err);
        const auto j = nlohmann::json::parse(test::read_file(out));
        CHECK(j["input"]["action_tokens"] == action["action_tokens"]);
        CHECK(j["token"] == action["action_tokens"][k]);
        // The position after the prompt's rows and the k tokens decoded before this one.
        CHECK(j["position"] == action["positions"].get<int64_t>() + k - 1);
        const float chosen = logit_of(logits, k, j["token"].get<int64_t>());
        CHECK(std::abs(j["logit"].get<double>() - chosen) <= 1e-5 * std::max(1.0f, std::abs(chosen)));
        if (k != 0) continue;
        // Zeroing the strongest promoter, measured by attribute, is forward's replace hook at 0:
        // for the first token the hooked forward decodes from the same rows.
        const auto& top = j["promoters"][0];
        REQUIRE(top.contains("zeroed_delta_logit"));
        const std::string set = (dir / "one.json").string(), hooked = (dir / "hooked.safetensors").string();
        test::write_neuron_set(set, model_dir.string(), {{top["layer"].get<int64_t>(), top["index"].get<int64_t>()}});
        const auto h = run_interp("forward " + frame + " --set " + quote(set) + " --mode replace --alpha 0 --json --out " +
                                  quote(hooked));
        REQUIRE_MESSAGE(h.status == 0, h.err);
        const double measured = logit_of(SafetensorsFile(hooked), 0, j["token"].get<int64_t>()) - chosen;
        CHECK(std::abs(top["zeroed_delta_logit"].get<double>() - measured) <= 1e-5);
    }
    // An episode's step, rendered as the policy sees it; LIBERO's wait steps have no action to attribute.
    const std::string policy = "attribute --policy " + quote(model_dir.string()) + " --suite goal --task 0 --seed 1";
    const auto out = dir / "step.json";
    const auto s = run_interp(policy + " --step 11 --dimension z --top 3 --ablate 0 --out " + quote(out.string()));
    REQUIRE_MESSAGE(s.status == 0, s.err);
    const auto sj = nlohmann::json::parse(test::read_file(out));
    CHECK(sj["input"]["step"] == 11);
    CHECK(sj["input"]["dimension"] == "z");
    CHECK(s.out.find("goal/") != std::string::npos);
    const auto wait = run_interp(policy + " --step 3");
    CHECK(wait.status == 2);
    CHECK(wait.err.find("one of LIBERO's 10 wait steps") != std::string::npos);
    const auto nothing = dir / "nothing.json";
    const auto bad = run_interp("attribute " + frame + " --dimension w --out " + quote(nothing.string()));
    CHECK(bad.status == 2);
    CHECK(bad.err.find("'w' is not an action dimension") != std::string::npos);
    CHECK_FALSE(test::fs::exists(nothing));
}

TEST_CASE("cli: --activations bf16 runs an OpenVLA checkpoint's prompt on the BF16 kernel, near the f32 logits, recorded by eval and read by reproduce") {
    test::TempDir dir;
    const auto model_dir = dir / "openvla", f32_dir = dir / "openvla-f32";
    model::SynthParams p = openvla_params();
    p.dtype = DType::BF16;
    test::synth(model_dir, p);
    const auto png = dir / "frame.png";
    png_write(png.string(), 256, 256, test_image(256, 256).rgb);
    const std::string frame = " --image " + quote(png.string()) + " --instruction 'open the drawer'";
    if (!gemm_bf16_available()) {
        const auto refused = run_interp("forward " + quote(model_dir.string()) + frame + " --activations bf16");
        CHECK(refused.status == 1);
        CHECK(refused.err.find("this CPU lacks AVX512-BF16 (use --activations f32)") != std::string::npos);
        return test::skip("this CPU lacks AVX512-BF16");
    }
    std::vector<std::vector<float>> logits;
    for (const char* a : {"f32", "bf16"}) {
        const auto out = dir / (std::string(a) + ".safetensors");
        const auto r = run_interp("forward " + quote(model_dir.string()) + frame + " --activations " + a + " --out " + quote(out.string()));
        REQUIRE_MESSAGE(r.status == 0, r.err);
        const SafetensorsFile file(out.string());
        const TensorInfo* t = file.find("action_logits");
        REQUIRE(t != nullptr);
        logits.emplace_back(t->numel());
        std::memcpy(logits.back().data(), file.data(*t), logits.back().size() * sizeof(float));
    }
    // The first action token's row comes from the prompt's products: rounded, but near.
    const int64_t vocab = static_cast<int64_t>(logits[0].size()) / 7;
    float err = 0, scale = 0;
    for (int64_t v = 0; v < vocab; ++v) {
        err = std::max(err, std::abs(logits[0][v] - logits[1][v]));
        scale = std::max(scale, std::abs(logits[0][v]));
    }
    MESSAGE("first action row, bf16 against f32 activations: ", err / scale, " of the row maximum");
    CHECK(err / scale > 1e-6);
    CHECK(err / scale <= 2e-2);

    // Recorded in the eval file, and reproduce runs the same way (bit for bit).
    const auto set = (dir / "set.json").string(), eval = (dir / "eval.json").string();
    test::write_neuron_set(set, model_dir.string(), {{0, 5}});
    const auto e = run_interp("eval --policy " + quote(model_dir.string()) + " --activations bf16 --set " + quote(set) +
                              " --concept height --controller static:5 --suite goal --task 0 --seeds 0 -q --no-baseline "
                              "--no-hook-effect --out " + quote(eval));
    REQUIRE_MESSAGE(e.status == 0, e.err);
    CHECK(nlohmann::json::parse(test::read_file(eval))["policy"]["activations"] == "bf16");
    const auto again = run_interp("reproduce " + quote(eval));
    const std::string said = again.out + again.err;
    CHECK_MESSAGE(again.status == 0, said);
    // The engine's kernel ("bf16 activations") is part of the provenance compared: an f32 rerun would differ.
    CHECK(again.out.find("provenance: the same build, libraries, kernels") != std::string::npos);

    // Refused in one line where it cannot run: F32 weights, the embedded policy, the scripted expert.
    test::synth(f32_dir, openvla_params());
    const auto f32 = run_interp("forward " + quote(f32_dir.string()) + frame + " --activations bf16");
    CHECK(f32.status == 1);
    CHECK(f32.err.find("--activations bf16 multiplies BF16 weights, and these are F32") != std::string::npos);
    CHECK(test::interp_lines(f32.err) == 1);
    const auto minivla = run_interp("sim --policy " + quote(INTERP_TESTS_DIR "/../models/minivla") + " --suite goal --task 0 --seeds 0 --activations bf16");
    CHECK(minivla.status == 1);
    CHECK(minivla.err.find("this policy folder computes in f32") != std::string::npos);
    const auto expert = run_interp("sim --suite goal --task 0 --seeds 0 --activations bf16");
    CHECK(expert.status == 2);
    const auto unknown = run_interp("forward " + quote(model_dir.string()) + frame + " --activations f16");
    CHECK(unknown.status == 2);
}

TEST_CASE("openvla: evidence records each step that asks the model, at the prompt's last position, and the report shows its frames") {
    test::TempDir dir;
    const auto model_dir = dir / "openvla";
    test::synth(model_dir, openvla_params());
    const std::string set = (dir / "set.json").string(), out = (dir / "e.json").string();
    const std::vector<std::pair<int64_t, int64_t>> neurons = {{0, 5}, {1, 17}};
    test::write_neuron_set(set, model_dir.string(), neurons);
    const auto r = run_interp("evidence -q --policy " + quote(model_dir.string()) + " --set " + quote(set) +
                              " --suite goal --task 0 --seeds 0 --threads 1 --unnorm-key synthetic --out " + quote(out));
    REQUIRE_MESSAGE(r.status == 0, r.err);
    const auto e = nlohmann::json::parse(test::read_file(out));
    REQUIRE(e["episodes"].size() == 1);
    const auto& ep = e["episodes"][0];
    // LIBERO's wait steps do not ask the model: the series start after them.
    CHECK(ep["first_step"] == vla::kLiberoWaitSteps);
    CHECK(e["policy"]["openvla"]["unnorm_key"] == "synthetic");  // so that the report runs it again alike
    REQUIRE(ep["activations"].size() > 1);
    CHECK(ep["phrase"].size() == ep["activations"].size());
    CHECK(ep["phrase"][0].size() == vla::kActionDims);
    CHECK(ep["phrase"][0][0].get<std::string>().rfind("x ", 0) == 0);
    for (const auto& s : e["neurons"][0]["top_steps"]) CHECK(s["step"].get<int>() >= vla::kLiberoWaitSteps);

    // The first recorded step, independently: the episode's env after the wait steps, its frame,
    // and every activation recorded over the whole forward, read at the prompt's last position.
    const vla::OpenVlaModel vla(model_dir.string(), 1);
    const sim::Suite suite = sim::Suite::named("goal");
    const sim::Task& task = suite.tasks[0];
    sim::Env env(*suite.scene);
    REQUIRE(sim::run_episode_until(suite, task, env, 0, [](const sim::Observation&) { return vla::libero_wait_command(); },
                                   vla::kLiberoWaitSteps));
    sim::Camera camera(*suite.scene, vla::kOpenVlaFrame, vla::kOpenVlaFrame);
    model::EngineState state = vla.engine().new_state();
    state.record_all = true;
    const vla::OpenVlaStep step = vla.act(state, camera.render(env, "front"), task.instruction, "synthetic");
    const int64_t d_ff = vla.checkpoint().config().d_ff, last = step.prompt_positions - 1;
    for (size_t k = 0; k < neurons.size(); ++k) {
        CAPTURE(k);
        const double expected = state.activations[neurons[k].first][last * d_ff + neurons[k].second];
        CHECK(std::abs(ep["activations"][0][k].get<double>() - expected) <= 5e-6 * (1 + 1e-6 * std::abs(expected)));  // the file rounds to 1e-5
    }
    const sim::Action command = vla::openvla_command(step.action);
    CHECK(std::abs(ep["command_m"][0][2].get<double>() - command.dz) <= 1e-7);  // rounded to 0.1 µm

    // Asked for frames, the report re-runs the episode to the neurons' top steps and shows the
    // scene there; not asked, it says how to ask (each step re-run is an action).
    const auto report = dir / "report";
    const std::string report_args = "report --model " + quote(model_dir.string()) + " --set " + quote(set) + " --evidence " + quote(out);
    auto rep = run_interp(report_args + " --step-frames 1 --out " + quote(report.string()));
    REQUIRE_MESSAGE(rep.status == 0, rep.err);
    const std::string frame = "evidence-frame-0-" + std::to_string(e["neurons"][0]["top_steps"][0]["step"].get<int>()) + ".png";
    CHECK(test::fs::exists(report / frame));
    rep = run_interp(report_args + " --out " + quote((dir / "plain").string()));
    REQUIRE_MESSAGE(rep.status == 0, rep.err);
    CHECK(rep.err.find("give --step-frames N to render them") != std::string::npos);
    CHECK(!test::fs::exists(dir / "plain" / frame));
}
