#include "ui/step-probe.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <future>
#include <numeric>

#include "src/core/error.h"
#include "src/core/progress.h"
#include "src/model/ffn-hook.h"
#include "src/sim/camera.h"
#include "src/sim/rollout.h"
#include "src/vla/openvla.h"
#include "src/vla/policy.h"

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

std::string joined(const std::vector<std::string>& parts) {
    std::string s;
    for (const std::string& p : parts) s += (s.empty() ? "" : " ") + p;
    return s;
}

// softmax(logits[0..n)), in double.
std::vector<double> softmax(const float* logits, int64_t n) {
    const double top = *std::max_element(logits, logits + n);
    std::vector<double> p(static_cast<size_t>(n));
    double sum = 0;
    for (int64_t i = 0; i < n; ++i) sum += p[i] = std::exp(double(logits[i]) - top);
    for (double& x : p) x /= sum;
    return p;
}

}  // namespace

struct StepProbe::Impl {
    std::unique_ptr<vla::PolicyModel> opened;
    const vla::VlaModel* embedded = nullptr;     // one of the two
    const vla::OpenVlaModel* openvla = nullptr;
    vla::OpenVlaOptions options;
    sim::Suite suite;
    std::vector<std::string> slot_names;
    std::vector<int64_t> every_row;  // OpenVLA's slots' words: each dimension's token is chosen over every logit row
    std::unique_ptr<EpisodeTrace> episode;
    std::unique_ptr<vla::PolicyRun> run;  // the kept episode's (the embedded policy's: its instruction's rows)
    std::unique_ptr<sim::Env> env;        // for frames and OpenVLA's replays, made on the first
    std::unique_ptr<sim::Camera> camera, policy_camera;
    int camera_w = 0, camera_h = 0;
    // OpenVLA: the prompt rows of the step asked last (its frame through the towers), which every
    // intervention on that step starts from.
    size_t prompt_step = SIZE_MAX;
    std::vector<float> prompt;
    // The episode being run (start), its progress, and the flag that stops it.
    struct Job {
        std::unique_ptr<EpisodeTrace> trace;
        std::unique_ptr<vla::PolicyRun> run;
    };
    Job run_episode(int task, uint64_t seed, int last);
    std::atomic<int> steps_done{0}, steps_planned{0};
    std::atomic<bool> cancelled{false};
    std::chrono::steady_clock::time_point started;
    std::future<Job> job;  // last, so that it is waited for before the rest goes

    const EpisodeTrace& kept(size_t step) const {
        if (!episode) fail("step view: no episode has been run");
        if (step >= episode->actions.size())
            fail("step view: step ", step, " is past the episode's end (0-", episode->actions.size() - 1, ")");
        return *episode;
    }
    // The env at kept step `step`: the physics is deterministic, so the episode's own actions bring
    // the scene back to it.
    sim::Env& replayed(size_t step) {
        const EpisodeTrace& e = kept(step);
        if (!env) env = std::make_unique<sim::Env>(*suite.scene);
        sim::run_episode_until(suite, suite.tasks[e.task], *env, e.seed, [&](const sim::Observation& o) { return e.actions[o.step]; },
                               static_cast<int>(step));
        return *env;
    }
    StepOutcome embedded_outcome(size_t step, const model::FfnHook& hook) const;
    StepOutcome openvla_outcome(size_t step, const model::FfnHook& hook);
};

StepProbe::StepProbe(const std::string& policy_dir, sim::Suite suite, const std::string& model_dir,
                     const std::string& fingerprint, const vla::OpenVlaOptions& openvla, int threads)
    : impl_(std::make_unique<Impl>()) {
    Impl& m = *impl_;
    m.opened = vla::policy_open(policy_dir, openvla, threads);
    m.options = openvla;
    m.embedded = dynamic_cast<const vla::VlaModel*>(m.opened.get());
    m.openvla = dynamic_cast<const vla::OpenVlaModel*>(m.opened.get());
    if (m.opened->checkpoint().fingerprint() != fingerprint)
        fail(policy_dir, ": its language model is not ", model_dir, " (fingerprint ", m.opened->checkpoint().fingerprint(),
             ", the workbench's ", fingerprint, "): give the policy whose neurons are curated");
    m.suite = std::move(suite);
    m.opened->check_suite(m.suite);
    if (m.embedded) {
        for (const vla::Slot& s : m.embedded->grammar().slots) m.slot_names.push_back(s.name);
    } else {
        for (int k = 0; k < vla::kActionDims; ++k) m.slot_names.push_back(vla::OpenVlaModel::dimension_name(k));
        m.every_row.resize(static_cast<size_t>(m.openvla->checkpoint().lm_head().rows()));
        std::iota(m.every_row.begin(), m.every_row.end(), int64_t{0});
    }
}

StepProbe::~StepProbe() { impl_->cancelled = true; }  // the job then stops before its next step

const sim::Suite& StepProbe::suite() const { return impl_->suite; }
const EpisodeTrace* StepProbe::episode() const { return impl_->episode.get(); }
int StepProbe::slots() const { return static_cast<int>(impl_->slot_names.size()); }
const std::string& StepProbe::slot_name(int slot) const { return impl_->slot_names.at(static_cast<size_t>(slot)); }

const std::vector<int64_t>& StepProbe::slot_words(int slot) const {
    if (impl_->embedded) return impl_->embedded->phrase().slot_words.at(static_cast<size_t>(slot));
    return impl_->every_row;
}

std::string StepProbe::word_label(int64_t token) const {
    const model::Tokenizer& tok = impl_->opened->checkpoint().tokenizer();
    if (impl_->embedded) return tok.word(token);
    const model::ActionTokenizer& actions = impl_->openvla->actions();
    if (token < actions.first_token() || token >= actions.first_token() + actions.bins()) return tok.word(token);
    char value[32];
    std::snprintf(value, sizeof value, "%+.3f", actions.value_of(token));
    return cat("bin ", actions.bin_of(token), " ", value);
}

bool StepProbe::asks_model(size_t step) const { return impl_->embedded || step >= static_cast<size_t>(vla::kLiberoWaitSteps); }
bool StepProbe::sees_frames() const { return impl_->openvla != nullptr; }

namespace {

struct Cancelled {};  // thrown inside a job's episode to stop it

}  // namespace

// One episode run for the kept trace, on the job's thread: it reads the model and the suite, which
// no one changes, and its own env, run and trace.
auto StepProbe::Impl::run_episode(int task, uint64_t seed, int last) -> Job {
    const std::string& instruction = suite.tasks[task].instruction;
    Job job;
    job.trace = std::make_unique<EpisodeTrace>();
    job.trace->task = task, job.trace->seed = seed;
    std::unique_ptr<vla::PolicyRun> run = embedded ? std::make_unique<vla::VlaPolicy>(*embedded, instruction) : opened->start(instruction);
    sim::Env env(*suite.scene);
    // On the terminal too: an OpenVLA-7B episode takes an hour or more.
    Progress progress(cat("step view: ", suite.tasks[task].name, " seed ", seed), static_cast<uint64_t>(steps_planned.load()), "steps");
    EpisodeTrace& trace = *job.trace;
    const auto act = [&](const sim::Observation& o) {
        if (cancelled) throw Cancelled{};
        const sim::Action action = run->act(o, env);
        progress.advance();
        ++steps_done;
        trace.observations.push_back(o);
        trace.actions.push_back(action);
        trace.phrases.push_back(joined(run->said()));
        return action;
    };
    sim::EpisodeResult result;
    if (last >= 0) trace.complete = !sim::run_episode_until(suite, suite.tasks[task], env, seed, act, last, &result);
    else result = sim::run_episode(suite, suite.tasks[task], env, seed, act);
    progress.finish();
    trace.success = result.success;
    // The embedded policy's run holds the instruction's rows every later step is asked with;
    // OpenVLA's holds a camera made on this thread, and is asked nothing more.
    if (embedded) job.run = std::move(run);
    return job;
}

void StepProbe::start(int task, uint64_t seed, int last) {
    Impl& m = *impl_;
    if (m.job.valid()) fail("step view: an episode is already running");
    if (task < 0 || task >= static_cast<int>(m.suite.tasks.size())) fail("step view: task ", task, " is not one of ", m.suite.name, "'s");
    m.cancelled = false;
    m.steps_done = 0;
    m.steps_planned = last >= 0 ? std::min(last + 1, m.suite.max_steps) : m.suite.max_steps;
    m.started = std::chrono::steady_clock::now();
    m.job = std::async(std::launch::async, [&m, task, seed, last] { return m.run_episode(task, seed, last); });
}

bool StepProbe::busy() const { return impl_->job.valid(); }

bool StepProbe::done() const {
    return impl_->job.valid() && impl_->job.wait_for(std::chrono::seconds(0)) == std::future_status::ready;
}

StepProbe::JobProgress StepProbe::progress() const {
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - impl_->started).count();
    return {impl_->steps_done.load(), impl_->steps_planned.load(), seconds};
}

void StepProbe::cancel() { impl_->cancelled = true; }

const EpisodeTrace* StepProbe::collect() {
    Impl& m = *impl_;
    if (!m.job.valid()) fail("step view: no episode is running");
    Impl::Job job;
    try {
        job = m.job.get();  // rethrows the episode's error; the future is spent either way
    } catch (const Cancelled&) {
        return nullptr;
    }
    m.episode = std::move(job.trace);
    m.run = std::move(job.run);
    m.prompt_step = SIZE_MAX;
    return m.episode.get();
}

const EpisodeTrace& StepProbe::run(int task, uint64_t seed, int last) {
    start(task, seed, last);
    return *collect();
}

StepOutcome StepProbe::Impl::embedded_outcome(size_t step, const model::FfnHook& hook) const {
    const EpisodeTrace& e = kept(step);
    // The action before the first step is the gripper open and no motion, as a fresh run's.
    const sim::Action previous = step == 0 ? sim::Action{} : e.actions[step - 1];
    auto& policy = static_cast<vla::VlaPolicy&>(*run);
    vla::StepOutcome o = policy.probe(e.observations[step], previous, hook);
    StepOutcome out;
    out.action = o.action;
    out.probabilities = std::move(o.probabilities);
    out.words = std::move(o.words);
    std::vector<std::string> words;
    for (const int64_t w : out.words) words.push_back(embedded->checkpoint().tokenizer().word(w));
    out.said = joined(words);
    out.inputs = std::move(o.inputs);
    out.first_slot_position = policy.first_slot_position();
    return out;
}

StepOutcome StepProbe::Impl::openvla_outcome(size_t step, const model::FfnHook& hook) {
    const EpisodeTrace& e = kept(step);
    if (step < static_cast<size_t>(vla::kLiberoWaitSteps))
        fail("step view: step ", step, " is one of LIBERO's ", vla::kLiberoWaitSteps, " wait steps, where the model is not asked (",
             vla::kLiberoWaitSteps, " on it is)");
    if (prompt_step != step) {  // the frame the run acted on, through the towers: once per step
        sim::Env& at = replayed(step);
        if (!policy_camera) policy_camera = std::make_unique<sim::Camera>(*suite.scene, vla::kOpenVlaFrame, vla::kOpenVlaFrame);
        prompt = openvla->prompt_inputs(policy_camera->render(at, "front"), suite.tasks[e.task].instruction);
        prompt_step = step;
    }
    model::EngineState state = openvla->engine().new_state();
    state.hook = hook;
    const vla::OpenVlaStep s = openvla->decode(state, prompt, options.unnorm_key);
    const int64_t rows = openvla->checkpoint().lm_head().rows();
    StepOutcome out;
    out.action = vla::openvla_command(s.action);
    for (int k = 0; k < vla::kActionDims; ++k) out.probabilities.push_back(softmax(s.action_logits.data() + k * rows, rows));
    out.words = s.tokens;
    out.said = joined(vla::openvla_said(s.action));
    out.inputs = prompt;
    const std::vector<float> fed = openvla->engine().embed({s.tokens.begin(), s.tokens.end() - 1});
    out.inputs.insert(out.inputs.end(), fed.begin(), fed.end());
    out.first_slot_position = s.prompt_positions - 1;
    return out;
}

StepOutcome StepProbe::outcome(size_t step, const std::vector<Intervention>& interventions) const {
    return impl_->embedded ? impl_->embedded_outcome(step, hook_of(interventions)) : impl_->openvla_outcome(step, hook_of(interventions));
}

Attribution StepProbe::attribute(const StepOutcome& outcome, size_t slot, const std::vector<Intervention>& interventions,
                                 const AttributionParams& params) const {
    if (slot >= outcome.words.size()) fail("step view: slot ", slot, " is not one of the ", outcome.words.size(), " slots");
    const model::Engine& engine = impl_->embedded ? impl_->embedded->engine() : impl_->openvla->engine();
    return attribute_inputs(engine, outcome.inputs, outcome.first_slot_position + static_cast<int64_t>(slot), outcome.words[slot],
                            hook_of(interventions), params);
}

RgbImage StepProbe::frame(size_t step, int width, int height) const {
    Impl& m = *impl_;
    if (!m.camera || m.camera_w != width || m.camera_h != height) {
        m.camera.reset();
        m.camera = std::make_unique<sim::Camera>(*m.suite.scene, width, height);
        m.camera_w = width, m.camera_h = height;
    }
    return m.camera->render(m.replayed(step));
}

}  // namespace interp::ui
