#include "ui/step-probe.h"

#include "src/core/error.h"
#include "src/model/ffn-hook.h"
#include "src/sim/camera.h"
#include "src/sim/rollout.h"

namespace interp::ui {

namespace {

model::FfnHook hook_of(const std::vector<Intervention>& interventions) {
    model::FfnHook hook;
    if (interventions.empty()) return hook;
    hook.mode = model::HookMode::replace;
    for (const Intervention& i : interventions) {
        hook.neurons.push_back(i.id);
        hook.alpha.push_back(i.alpha);
    }
    return hook;
}

}  // namespace

std::string phrase_of(const vla::VlaModel& model, const std::vector<int64_t>& words) {
    std::string phrase;
    for (const int64_t w : words) {
        if (!phrase.empty()) phrase += ' ';
        phrase += model.checkpoint().tokenizer().word(w);
    }
    return phrase;
}

struct StepProbe::Impl {
    std::unique_ptr<vla::PolicyModel> opened;
    const vla::VlaModel* model = nullptr;
    sim::Suite suite;
    std::unique_ptr<EpisodeTrace> episode;
    std::unique_ptr<vla::VlaPolicy> policy;  // the kept episode's run: its instruction's rows
    std::unique_ptr<sim::Env> env;           // for frames, made on the first
    std::unique_ptr<sim::Camera> camera;
    int camera_w = 0, camera_h = 0;

    const EpisodeTrace& kept(size_t step) const {
        if (!episode) fail("step view: no episode has been run");
        if (step >= episode->actions.size())
            fail("step view: step ", step, " is past the episode's end (0-", episode->actions.size() - 1, ")");
        return *episode;
    }
};

StepProbe::StepProbe(const std::string& policy_dir, const std::string& suite, const std::string& model_dir,
                     const std::string& fingerprint)
    : impl_(std::make_unique<Impl>()) {
    impl_->opened = vla::policy_open(policy_dir);
    impl_->model = dynamic_cast<const vla::VlaModel*>(impl_->opened.get());
    if (!impl_->model) fail(policy_dir, ": the step view runs the embedded policy; an OpenVLA checkpoint's is not built yet");
    if (impl_->model->checkpoint().fingerprint() != fingerprint)
        fail(policy_dir, ": its language model is not ", model_dir, " (fingerprint ", impl_->model->checkpoint().fingerprint(),
             ", the workbench's ", fingerprint, "): give the policy whose neurons are curated");
    impl_->suite = sim::Suite::open(suite);
    impl_->model->check_suite(impl_->suite);
}

StepProbe::~StepProbe() = default;

const sim::Suite& StepProbe::suite() const { return impl_->suite; }
const vla::VlaModel& StepProbe::model() const { return *impl_->model; }
const EpisodeTrace* StepProbe::episode() const { return impl_->episode.get(); }

const EpisodeTrace& StepProbe::run(int task, uint64_t seed) {
    const sim::Suite& suite = impl_->suite;
    if (task < 0 || task >= static_cast<int>(suite.tasks.size())) fail("step view: task ", task, " is not one of ", suite.name, "'s");
    auto trace = std::make_unique<EpisodeTrace>();
    trace->task = task, trace->seed = seed;
    auto policy = std::make_unique<vla::VlaPolicy>(*impl_->model, suite.tasks[task].instruction);
    sim::Env env(*suite.scene);
    const sim::EpisodeResult result = sim::run_episode(suite, suite.tasks[task], env, seed, [&](const sim::Observation& o) {
        const sim::Action action = policy->act(o);
        trace->observations.push_back(o);
        trace->actions.push_back(action);
        trace->phrases.push_back(phrase_of(*impl_->model, policy->words()));
        return action;
    });
    trace->success = result.success;
    impl_->episode = std::move(trace);
    impl_->policy = std::move(policy);
    return *impl_->episode;
}

vla::StepOutcome StepProbe::outcome(size_t step, const std::vector<Intervention>& interventions) const {
    const EpisodeTrace& e = impl_->kept(step);
    // The action before the first step is the gripper open and no motion, as a fresh run's.
    const sim::Action previous = step == 0 ? sim::Action{} : e.actions[step - 1];
    return impl_->policy->probe(e.observations[step], previous, hook_of(interventions));
}

Attribution StepProbe::attribute(const vla::StepOutcome& outcome, size_t slot, const std::vector<Intervention>& interventions,
                                 const AttributionParams& params) const {
    if (slot >= outcome.words.size()) fail("step view: slot ", slot, " is not one of the phrase's ", outcome.words.size());
    const int64_t position = impl_->policy->first_slot_position() + static_cast<int64_t>(slot);
    return attribute_inputs(impl_->model->engine(), outcome.inputs, position, outcome.words[slot], hook_of(interventions), params);
}

RgbImage StepProbe::frame(size_t step, int width, int height) const {
    const EpisodeTrace& e = impl_->kept(step);
    const sim::Suite& suite = impl_->suite;
    if (!impl_->env) impl_->env = std::make_unique<sim::Env>(*suite.scene);
    if (!impl_->camera || impl_->camera_w != width || impl_->camera_h != height) {
        impl_->camera.reset();
        impl_->camera = std::make_unique<sim::Camera>(*suite.scene, width, height);
        impl_->camera_w = width, impl_->camera_h = height;
    }
    // The physics is deterministic: the episode's own actions bring the scene back to the step.
    sim::run_episode_until(suite, suite.tasks[e.task], *impl_->env, e.seed, [&](const sim::Observation& o) { return e.actions[o.step]; },
                           static_cast<int>(step));
    return impl_->camera->render(*impl_->env);
}

}  // namespace interp::ui
