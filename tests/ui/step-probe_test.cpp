// The step view's probe (ui/step-probe.h) on the tiny policy: a kept step asked again is the
// episode's own step; a neuron set to α gives what the engine gives with that hook on the step's
// rows; the top attributed neuron switched off moves its word's logit as attribution measured; a
// frame is the scene `interp sim --frames` rendered at that step; bad input is one line.
#include <doctest/doctest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>
#include <thread>

#include <stb_image.h>

#include "helpers.h"
#include "src/model/ffn-hook.h"
#include "src/model/synth.h"
#include "src/vla/openvla.h"
#include "src/vla/policy.h"
#include "ui/step-probe.h"
#include "vla/policy-fixture.h"

using interp::ui::Intervention;
using interp::ui::StepProbe;
using test::quote;

namespace {

std::string fingerprint_of(const std::string& dir) { return interp::model::Checkpoint(dir).fingerprint(); }

// A kept step asked again against the episode as it ran: the same command and the same words.
void check_as_run(const interp::ui::StepOutcome& o, const interp::ui::EpisodeTrace& e, size_t k) {
    CHECK(o.action.dx == e.actions[k].dx);
    CHECK(o.action.dy == e.actions[k].dy);
    CHECK(o.action.dz == e.actions[k].dz);
    CHECK(o.action.gripper == e.actions[k].gripper);
    CHECK(o.said == e.phrases[k]);
}

// Slot 0's word probabilities from the step's prompt rows, with `hook`, by the engine directly.
std::vector<double> first_slot(const interp::vla::VlaModel& m, const std::vector<float>& inputs, const interp::model::FfnHook& hook) {
    const int64_t d = m.checkpoint().config().d_model;
    const size_t prompt = inputs.size() / d - (m.grammar().slots.size() - 1);  // less the fed words' rows
    interp::model::EngineState state = m.engine().new_state();
    state.hook = hook;
    const std::vector<float> logits =
        m.engine().forward_embeddings(state, std::vector<float>(inputs.begin(), inputs.begin() + prompt * d), false);
    const std::vector<int64_t>& words = m.phrase().slot_words[0];
    double top = -1e30, sum = 0;
    for (int64_t w : words) top = std::max<double>(top, logits[w]);
    std::vector<double> p;
    for (int64_t w : words) sum += std::exp(logits[w] - top), p.push_back(std::exp(logits[w] - top));
    for (double& x : p) x /= sum;
    return p;
}

}  // namespace

TEST_CASE("ui step probe: a kept step asked again is the episode's own, and a neuron set to alpha is the engine's forward with that hook") {
    const std::string policy = test::tiny_policy();
    StepProbe probe(policy, interp::sim::Suite::named("goal"), policy, fingerprint_of(policy));
    CHECK(probe.episode() == nullptr);
    const interp::ui::EpisodeTrace& e = probe.run(1, 0);
    REQUIRE(e.actions.size() > 10);
    CHECK(e.phrases.size() == e.actions.size());
    for (size_t k : {size_t{0}, size_t{7}, e.actions.size() - 1}) {
        CAPTURE(k);
        CHECK(e.observations[k].step == static_cast<int>(k));
        check_as_run(probe.outcome(k, {}), e, k);
    }

    const size_t k = 7;
    const interp::ui::StepOutcome as_run = probe.outcome(k, {});
    const std::vector<Intervention> set = {{{1, 10}, 0}, {{0, 3}, 4.5f}};
    const interp::ui::StepOutcome steered = probe.outcome(k, set);
    const interp::model::FfnHook hook = interp::model::ffn_hook_make({{1, 10}, {0, 3}}, interp::model::HookMode::replace, 0);
    interp::model::FfnHook with_alpha = hook;
    with_alpha.alpha = {0, 4.5f};
    const interp::vla::VlaModel model(policy);
    const std::vector<double> expected = first_slot(model, steered.inputs, with_alpha);
    REQUIRE(expected.size() == steered.probabilities[0].size());
    for (size_t w = 0; w < expected.size(); ++w) CHECK(steered.probabilities[0][w] == doctest::Approx(expected[w]).epsilon(1e-9));
    CHECK(steered.probabilities[0] != as_run.probabilities[0]);
    // Asking under a hook leaves the kept step as it was.
    CHECK(probe.outcome(k, {}).probabilities == as_run.probabilities);

    // Zeroing the strongest neuron of the z word, as the view's "off" does, changes its logit as
    // attribution's own ablation measured: the step view and `interp attribute` agree.
    interp::AttributionParams params;
    params.top = 3, params.ablate = 1;
    const interp::Attribution a = probe.attribute(as_run, 0, {}, params);
    std::vector<interp::NeuronContribution> listed = a.promoters;
    listed.insert(listed.end(), a.suppressors.begin(), a.suppressors.end());
    const auto strongest = std::find_if(listed.begin(), listed.end(), [](const auto& c) { return c.ablated; });
    REQUIRE(strongest != listed.end());
    const interp::Attribution off = probe.attribute(probe.outcome(k, {{strongest->id, 0}}), 0, {{strongest->id, 0}}, params);
    CHECK(off.token == a.token);
    CHECK(off.logit - a.logit == doctest::Approx(strongest->ablation).epsilon(1e-4));
}

TEST_CASE("ui step probe: a step's frame is the scene interp sim --frames renders at that step") {
    const std::string policy = test::tiny_policy();
    test::TempDir tmp;
    auto r = test::run_interp("sim --suite goal --task 1 --seed 0 --policy " + quote(policy) + " --frames " +
                              quote((tmp / "frames").string()) + " --frame-every 5");
    REQUIRE_MESSAGE(r.status == 0, r.err);
    StepProbe probe(policy, interp::sim::Suite::named("goal"), policy, fingerprint_of(policy));
    probe.run(1, 0);
    int w = 0, h = 0, n = 0;
    unsigned char* px = stbi_load((tmp / "frames" / "frame_0002.png").c_str(), &w, &h, &n, 3);  // step 10
    REQUIRE(px != nullptr);
    const std::vector<uint8_t> sim(px, px + static_cast<size_t>(w) * h * 3);
    stbi_image_free(px);
    const interp::RgbImage at10 = probe.frame(10, w, h);
    CHECK(at10.rgb == sim);
    const interp::RgbImage at0 = probe.frame(0, w, h);
    CHECK(at0.rgb != at10.rgb);
    CHECK(probe.frame(10, w, h).rgb == at10.rgb);  // the replay starts again from the seed's layout
}

TEST_CASE("ui step probe: another model's policy, a step past the end and a suite it cannot act in are one line") {
    const std::string policy = test::tiny_policy();
    test::TempDir tmp;
    test::synth(tmp / "other", test::small_params());
    const std::string other = (tmp / "other").string();
    CHECK(test::error_of([&] { StepProbe(policy, interp::sim::Suite::named("goal"), other, fingerprint_of(other)); }).find("its language model is not") !=
          std::string::npos);
    StepProbe probe(policy, interp::sim::Suite::named("goal"), policy, fingerprint_of(policy));
    CHECK(test::error_of([&] { probe.outcome(0, {}); }).find("no episode has been run") != std::string::npos);
    const size_t steps = probe.run(0, 1).actions.size();
    CHECK(test::error_of([&] { probe.outcome(steps, {}); }).find("past the episode's end") != std::string::npos);
}

TEST_CASE("ui step probe: an OpenVLA checkpoint's kept step asked again is the episode's own, a neuron set to alpha is decode's with that hook, and its wait steps ask no model") {
    test::TempDir tmp;
    const std::string dir = test::synth_openvla(tmp.path());
    const std::string suite_file = test::short_goal_suite(tmp.path(), 24);

    StepProbe probe(dir, interp::sim::Suite::load(suite_file), dir, fingerprint_of(dir), {}, 2);
    const interp::vla::OpenVlaModel model(dir, 2);
    const int64_t rows = model.checkpoint().lm_head().rows();
    REQUIRE(probe.slots() == 7);
    CHECK(probe.slot_name(2) == "z");
    CHECK(probe.slot_words(6).size() == static_cast<size_t>(rows));
    const int64_t first_action = model.actions().first_token();
    CHECK(probe.word_label(first_action) == "bin 254 +0.996");
    CHECK(probe.word_label(model.checkpoint().tokenizer().bos_id()) == model.checkpoint().tokenizer().word(model.checkpoint().tokenizer().bos_id()));

    const interp::ui::EpisodeTrace& e = probe.run(0, 0);
    REQUIRE(e.actions.size() == 24);
    CHECK(e.complete);
    for (size_t k = 0; k < 10; ++k) {
        CHECK_FALSE(probe.asks_model(k));
        CHECK(e.phrases[k].empty());
    }
    CHECK(test::error_of([&] { probe.outcome(3, {}); }).find("one of LIBERO's 10 wait steps") != std::string::npos);
    CHECK(probe.frame(3, 64, 48).width == 64);  // a wait step's scene is still shown

    for (size_t k : {size_t{10}, size_t{17}, size_t{23}}) {
        CAPTURE(k);
        REQUIRE(probe.asks_model(k));
        const interp::ui::StepOutcome o = probe.outcome(k, {});
        // The scene replayed to the step and rendered again gives the frame the run acted on.
        check_as_run(o, e, k);
        CHECK(o.said.rfind("x ", 0) == 0);
        REQUIRE(o.probabilities.size() == 7);
        for (int s = 0; s < 7; ++s) {
            const std::vector<double>& p = o.probabilities[s];
            CHECK(std::accumulate(p.begin(), p.end(), 0.0) == doctest::Approx(1.0));
            CHECK(std::max_element(p.begin(), p.end()) - p.begin() == o.words[s]);  // greedy over every row
        }
    }

    // Neurons set to α: what decode gives with that hook from the step's own prompt rows.
    const size_t k = 12;
    const interp::ui::StepOutcome as_run = probe.outcome(k, {});
    const std::vector<Intervention> set = {{{1, 17}, 40.0f}, {{0, 3}, -40.0f}, {{1, 5}, 40.0f}};
    const interp::ui::StepOutcome steered = probe.outcome(k, set);
    interp::model::FfnHook hook = interp::model::ffn_hook_make({{1, 17}, {0, 3}, {1, 5}}, interp::model::HookMode::replace, 0);
    hook.alpha = {40.0f, -40.0f, 40.0f};
    interp::model::EngineState state = model.engine().new_state();
    state.hook = hook;
    const int64_t d = model.checkpoint().config().d_model, prompt = steered.first_slot_position + 1;
    const interp::vla::OpenVlaStep expected =
        model.decode(state, std::vector<float>(steered.inputs.begin(), steered.inputs.begin() + prompt * d), "");
    CHECK(expected.tokens == steered.words);
    CHECK(static_cast<int64_t>(steered.inputs.size()) == (prompt + 6) * d);
    for (int s = 0; s < 7; ++s) {
        const float* logits = expected.action_logits.data() + s * rows;
        const double top = *std::max_element(logits, logits + rows);
        double sum = 0;
        for (int64_t i = 0; i < rows; ++i) sum += std::exp(logits[i] - top);
        const int64_t w = steered.words[s];
        CHECK(steered.probabilities[s][w] == doctest::Approx(std::exp(logits[w] - top) / sum).epsilon(1e-9));
    }
    CHECK(steered.probabilities[0] != as_run.probabilities[0]);
    CHECK(probe.outcome(k, {}).probabilities == as_run.probabilities);  // the kept step as it was

    // The strongest neuron of z's token switched off moves its logit as attribution's ablation measured.
    interp::AttributionParams params;
    params.top = 3, params.ablate = 1;
    const interp::Attribution a = probe.attribute(as_run, 2, {}, params);
    CHECK(a.token == as_run.words[2]);
    CHECK(a.position == as_run.first_slot_position + 2);
    std::vector<interp::NeuronContribution> listed = a.promoters;
    listed.insert(listed.end(), a.suppressors.begin(), a.suppressors.end());
    const auto strongest = std::find_if(listed.begin(), listed.end(), [](const auto& c) { return c.ablated; });
    REQUIRE(strongest != listed.end());
    const interp::Attribution off = probe.attribute(as_run, 2, {{strongest->id, 0}}, params);  // the same rows and token
    CHECK(off.token == a.token);
    CHECK(off.logit - a.logit == doctest::Approx(strongest->ablation).epsilon(1e-4));

    // Run only to a step (the evidence's "open"): the same steps as the whole episode's, up to it.
    const std::vector<interp::sim::Action> whole = e.actions;
    const interp::ui::EpisodeTrace& part = probe.run(0, 0, 15);
    CHECK_FALSE(part.complete);
    REQUIRE(part.actions.size() == 16);
    for (size_t s = 0; s < part.actions.size(); ++s) CHECK(part.actions[s].dz == whole[s].dz);
    CHECK(probe.outcome(15, {}).action.dx == whole[15].dx);
    CHECK(test::error_of([&] { probe.outcome(16, {}); }).find("past the episode's end") != std::string::npos);
}

TEST_CASE("ui step probe: an episode on its own thread is busy until collected, counts its steps, and stopped keeps the episode before") {
    {
        // OpenVLA's goal episode takes seconds here (300 steps of towers and language model): far
        // from done when it is stopped, at its next step.
        test::TempDir tmp;
        const std::string dir = test::synth_openvla(tmp.path());
        StepProbe probe(dir, interp::sim::Suite::named("goal"), dir, fingerprint_of(dir), {}, 2);
        const size_t kept = probe.run(1, 0, 12).actions.size();
        CHECK_FALSE(probe.busy());
        probe.start(0, 3);
        CHECK(probe.busy());
        CHECK(test::error_of([&] { probe.start(0, 4); }).find("already running") != std::string::npos);
        probe.cancel();
        CHECK(probe.collect() == nullptr);
        CHECK(probe.progress().steps < 300);
        CHECK_FALSE(probe.busy());
        REQUIRE(probe.episode() != nullptr);
        CHECK(probe.episode()->task == 1);
        CHECK(probe.episode()->actions.size() == kept);
    }

    const std::string policy = test::tiny_policy();
    StepProbe probe(policy, interp::sim::Suite::named("goal"), policy, fingerprint_of(policy));
    probe.start(0, 3);
    while (!probe.done()) std::this_thread::sleep_for(std::chrono::milliseconds(5));
    const StepProbe::JobProgress p = probe.progress();
    const interp::ui::EpisodeTrace* e = probe.collect();
    REQUIRE(e != nullptr);
    CHECK(e->task == 0);
    CHECK(p.planned == 300);
    CHECK(p.steps == static_cast<int>(e->actions.size()));
    CHECK(test::error_of([&] { probe.collect(); }).find("no episode is running") != std::string::npos);
}
