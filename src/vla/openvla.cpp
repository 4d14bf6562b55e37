#include "src/vla/openvla.h"

#include <algorithm>
#include <cctype>
#include <cstdio>

#include "src/core/error.h"
#include "src/core/threads.h"
#include "src/sim/camera.h"

namespace interp::vla {

namespace {

vision::OpenVlaVision vision_of(const model::Checkpoint& ck) {
    if (!vision::has_vision(ck))
        fail(ck.dir(), ": no image path (no tensor '", vision::kFeaturizer,
             "patch_embed.proj.weight'): --image needs an OpenVLA checkpoint with its vision towers");
    return vision::OpenVlaVision(ck);
}

std::string lower(std::string s) {
    std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    return s;
}

int64_t argmax(const float* v, int64_t n) { return std::max_element(v, v + n) - v; }

// One episode: its own KV cache and hook, and a camera made on the thread that acts.
class OpenVlaRun : public PolicyRun {
public:
    OpenVlaRun(const OpenVlaModel& model, std::string instruction, std::string key)
        : model_(model), instruction_(std::move(instruction)), key_(std::move(key)), state_(model.engine().new_state()) {}

    sim::Action act(const sim::Observation&, sim::Env& env) override {
        said_.clear(), prompt_.clear();
        if (waited_ < kLiberoWaitSteps) {
            ++waited_;
            return libero_wait_command();
        }
        OpenVlaStep step = model_step(env);
        said_ = openvla_said(step.action);
        prompt_ = std::move(step.prompt_activations);
        return openvla_command(step.action);
    }
    // Each step is a prompt of its own (no memory between steps): only the hook's mode is put back.
    sim::Action act_unhooked(const sim::Observation&, sim::Env& env) override {
        if (waited_ < kLiberoWaitSteps) return libero_wait_command();
        const model::HookMode mode = state_.hook.mode;
        state_.hook.mode = model::HookMode::none;
        const sim::Action action = openvla_command(model_step(env).action);
        state_.hook.mode = mode;
        return action;
    }
    model::FfnHook& hook() override { return state_.hook; }
    const model::EngineState& state() const override { return state_; }
    std::vector<std::string> said() const override { return said_; }
    const std::vector<float>& prompt_activations() const override { return prompt_; }

private:
    OpenVlaStep model_step(sim::Env& env) {
        if (!camera_) camera_ = std::make_unique<sim::Camera>(env.scene(), kOpenVlaFrame, kOpenVlaFrame);
        return model_.act(state_, camera_->render(env, "front"), instruction_, key_);
    }
    const OpenVlaModel& model_;
    std::string instruction_, key_;
    model::EngineState state_;
    std::unique_ptr<sim::Camera> camera_;
    int waited_ = 0;                // LIBERO's wait steps taken so far
    std::vector<std::string> said_;  // the last step's, when it asked the model
    std::vector<float> prompt_;
};

}  // namespace

std::vector<std::string> openvla_said(const std::vector<double>& action) {
    std::vector<std::string> said;
    for (size_t k = 0; k < action.size(); ++k) {
        char value[32];
        std::snprintf(value, sizeof value, "%+.3f", action[k]);
        said.push_back(cat(OpenVlaModel::dimension_name(static_cast<int>(k)), " ", value));
    }
    return said;
}

sim::Action libero_wait_command() {
    sim::Action command;  // no motion
    command.gripper = -1.0;  // open
    return command;
}

sim::Action openvla_command(const std::vector<double>& a) {
    if (a.size() != kActionDims) fail("openvla: an action of ", a.size(), " dimensions, not ", kActionDims);
    sim::Action command;
    command.dx = std::clamp(a[0], -1.0, 1.0) * kOpenVlaMaxStep;
    command.dy = std::clamp(a[1], -1.0, 1.0) * kOpenVlaMaxStep;
    command.dz = std::clamp(a[2], -1.0, 1.0) * kOpenVlaMaxStep;
    const double g = 2.0 * a[6] - 1.0;
    command.gripper = g > 0 ? -1.0 : g < 0 ? 1.0 : 0.0;
    return command;
}

OpenVlaModel::OpenVlaModel(const std::string& dir, int threads, const OpenVlaOptions& options)
    : ck_(dir), engine_(ck_, threads, options.activations), vision_(vision_of(ck_)), actions_(model::ActionTokenizer::for_checkpoint(ck_)),
      threads_(core::thread_count(threads)), options_(options) {
    if (!ck_.tokenizer().available()) fail(dir, ": no tokenizer.model (the prompt is text)");
}

void OpenVlaModel::check_suite(const sim::Suite& suite) const {
    (void)model::action_stats(ck_, options_.unnorm_key);
    const sim::Camera probe(*suite.scene, kOpenVlaFrame, kOpenVlaFrame);  // the scene's offscreen buffer holds the frame
}

std::unique_ptr<PolicyRun> OpenVlaModel::start(const std::string& instruction) const {
    return std::make_unique<OpenVlaRun>(*this, instruction, options_.unnorm_key);
}

std::optional<std::pair<int, double>> OpenVlaModel::word_axis(const std::string& word) const {
    const std::string bare = model::without_word_marker(word);
    static const std::pair<const char*, std::pair<int, double>> kMotion[] = {
        {"forward", {0, 1.0}}, {"backward", {0, -1.0}}, {"left", {1, 1.0}}, {"right", {1, -1.0}}, {"up", {2, 1.0}}, {"down", {2, -1.0}}};
    for (const auto& [name, axis] : kMotion)
        if (bare == name) return axis;
    return std::nullopt;
}

std::vector<int64_t> OpenVlaModel::prompt_tokens(const std::string& instruction) const {
    const model::Tokenizer& tok = ck_.tokenizer();
    std::vector<int64_t> ids = tok.encode("In: What action should the robot take to " + lower(instruction) + "?\nOut:");
    const auto space = tok.find_piece("\xe2\x96\x81");  // "▁", which predict_action appends
    if (!space) fail(ck_.dir(), ": tokenizer.model has no piece \"\xe2\x96\x81\" (OpenVLA's prompt ends with it)");
    if (ids.empty() || ids.back() != *space) ids.push_back(*space);
    return ids;
}

std::vector<float> OpenVlaModel::prompt_inputs(const RgbImage& image, const std::string& instruction) const {
    const int64_t side = vision_.image();
    RgbImage sized = image.width == side && image.height == side ? image : vision::resize_bicubic(image, static_cast<int>(side), static_cast<int>(side));
    if (options_.center_crop) sized = vision::center_crop(sized, kCenterCropArea);
    const std::vector<float> pixels = vision::openvla_pixels(sized);
    const std::vector<float> patches =
        vision_.project(vision_.features(pixels.data(), threads_, options_.activations), threads_, options_.activations);
    std::vector<float> inputs = engine_.embed({ck_.tokenizer().bos_id()});
    inputs.insert(inputs.end(), patches.begin(), patches.end());
    const std::vector<float> text = engine_.embed(prompt_tokens(instruction));
    inputs.insert(inputs.end(), text.begin(), text.end());
    return inputs;
}

const char* OpenVlaModel::dimension_name(int k) {
    static const char* const names[kActionDims] = {"x", "y", "z", "roll", "pitch", "yaw", "gripper"};
    return k >= 0 && k < kActionDims ? names[k] : "?";
}

OpenVlaStep OpenVlaModel::act(model::EngineState& state, const RgbImage& image, const std::string& instruction,
                              const std::string& key) const {
    return decode(state, prompt_inputs(image, instruction), key);
}

OpenVlaStep OpenVlaModel::decode(model::EngineState& state, const std::vector<float>& inputs, const std::string& key) const {
    const model::ActionStats stats = model::action_stats(ck_, key);
    if (stats.q01.size() != kActionDims)
        fail(ck_.dir(), "/config.json: norm_stats action statistics have ", stats.q01.size(), " dimensions, not ", kActionDims);
    const int64_t d = ck_.config().d_model, rows = ck_.lm_head().rows();

    OpenVlaStep step;
    step.prompt_positions = static_cast<int64_t>(inputs.size()) / d;
    step.unnorm_key = key.empty() ? ck_.config().raw["norm_stats"].begin().key() : key;
    state.position = 0;
    std::vector<float> logits = engine_.forward_embeddings(state, inputs, false);
    if (state.hook.record) step.prompt_activations = state.recorded;
    for (int k = 0; k < kActionDims; ++k) {
        const int64_t token = argmax(logits.data(), rows);
        step.tokens.push_back(token);
        step.action_logits.insert(step.action_logits.end(), logits.begin(), logits.end());
        if (k + 1 < kActionDims) logits = engine_.forward(state, {token}, false);
    }
    for (int64_t t : step.tokens) {
        step.normalized.push_back(actions_.value_of(t));
        step.bins.push_back(actions_.bin_of(t));
    }
    step.action = model::unnormalize_action(step.normalized, stats);
    return step;
}

}  // namespace interp::vla
