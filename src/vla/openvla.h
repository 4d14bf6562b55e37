// OpenVLA acting on one frame, as its predict_action does: the image through the vision path
// (vision/openvla-vision.h), the prompt
//
//   BOS, the 256 projected patches, "In: What action should the robot take to {instruction,
//   lower-cased}?\nOut:", then "▁" (29871 in LLaMA-2's tokenizer) unless the prompt ends with it,
//
// one forward over all of it, then 7 action tokens chosen greedily over every logit row, each fed
// back through the KV cache (the last is not fed). Each token's bin is clip(V − id − 1, 0, 254)
// (model/actions.h), its value that bin's centre, and the action un-normalised with
// norm_stats[KEY].action where the mask is set.
//
// Acting in the simulator (vla/policy-model.h): each step renders the episode's env from the
// scene's "front" camera at 256 × 256 (LIBERO's agentview size; our renders are upright, which
// is what LIBERO's 180° flip of robosuite's frames gives), and the action becomes the command by
// openvla_command below. As LIBERO's evaluation does, an episode's first kLiberoWaitSteps steps
// send the wait command (no motion, gripper open) without asking the model, while the objects
// settle; they are the first half of the runner's 20 unsteered warm-up steps, whose second half
// is the model acting. LIBERO's JPEG round trip is not reproduced.
//
// OpenVlaModel is read-only after load and may be shared by threads; an EngineState is one run's.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "src/model/actions.h"
#include "src/model/checkpoint.h"
#include "src/model/engine.h"
#include "src/vision/image.h"
#include "src/vision/openvla-vision.h"
#include "src/vla/policy-model.h"

namespace interp::vla {

inline constexpr int kActionDims = 7;
inline constexpr int kOpenVlaFrame = 256;       // the rendered frame's side, pixels
inline constexpr double kOpenVlaMaxStep = 0.02;  // m per control step at |Δ| = 1: the simulator's limit
inline constexpr double kCenterCropArea = 0.9;   // OpenVLA's LIBERO evaluation: crop_scale
inline constexpr int kLiberoWaitSteps = 10;      // LIBERO's evaluation: num_steps_wait

struct OpenVlaStep {
    std::vector<int64_t> tokens;       // the 7 action tokens
    std::vector<int64_t> bins;         // their bins, 0..254
    std::vector<double> normalized;    // bin centres in [-1, 1]
    std::vector<double> action;        // un-normalised with norm_stats[unnorm_key]
    std::string unnorm_key;
    std::vector<float> action_logits;  // 7 × vocabulary rows: the logits each token was chosen from
    int64_t prompt_positions = 0;      // BOS + patches + prompt tokens
    // With the state's hook recording: its neurons' pre-hook activations at the prompt's last
    // position, where the first action token is predicted (state.recorded then holds the last
    // token fed's).
    std::vector<float> prompt_activations;
};

// The simulator's command for an un-normalised OpenVLA action: the position deltas clipped to
// [-1, 1] and scaled by kOpenVlaMaxStep (LIBERO's controller reads them in [-1, 1] as well); the
// rotation deltas dropped (the simulated arm keeps its orientation); the gripper g (OpenVLA: 1
// open, 0 closed) as LIBERO maps it, -sign(2g - 1) (-1 open, +1 close).
sim::Action openvla_command(const std::vector<double>& action);
// What an un-normalised action says, for a person to read: "x +0.412", one entry per dimension.
std::vector<std::string> openvla_said(const std::vector<double>& action);
// LIBERO's dummy action during its wait steps, as the simulator's command: no motion, gripper open.
sim::Action libero_wait_command();

class OpenVlaModel : public PolicyModel {
public:
    // Opens an OpenVLA checkpoint: the LLaMA part, the image path and the action tokenizer, run on
    // `threads` (0: every core). Throws Error, one line, for a checkpoint without towers ("no
    // image path"), bf16 activations it cannot run (model::check_activations), or any fault the
    // parts find.
    OpenVlaModel(const std::string& dir, int threads, const OpenVlaOptions& options = {});
    OpenVlaModel(const OpenVlaModel&) = delete;  // the engine refers to the checkpoint
    OpenVlaModel& operator=(const OpenVlaModel&) = delete;

    const std::string& dir() const override { return ck_.dir(); }
    const model::Checkpoint& checkpoint() const override { return ck_; }
    // Checks the scene can be rendered at kOpenVlaFrame and the norm_stats key exists.
    void check_suite(const sim::Suite& suite) const override;
    // An episode's run: a frame rendered and acted on at every step.
    std::unique_ptr<PolicyRun> start(const std::string& instruction) const override;
    // The motion words along LIBERO's action frame (the simulator's): forward/backward ±x,
    // left/right ±y, up/down ±z.
    std::optional<std::pair<int, double>> word_axis(const std::string& word) const override;
    const model::Engine& engine() const { return engine_; }
    const vision::OpenVlaVision& vision() const { return vision_; }
    const model::ActionTokenizer& actions() const { return actions_; }
    int threads() const { return threads_; }

    // The prompt's token ids after BOS (BOS itself is the first row, the patches follow it).
    std::vector<int64_t> prompt_tokens(const std::string& instruction) const;
    // The statistics for `key` (empty: the only one). Throws Error listing the known keys.
    model::ActionStats stats(const std::string& key) const { return model::action_stats(ck_, key); }

    // The rows one frame's forward starts from, [prompt positions, d_model]: BOS, the 256 projected
    // patches, the prompt's tokens; `image` any size, resized (and cropped) as the processor does.
    std::vector<float> prompt_inputs(const RgbImage& image, const std::string& instruction) const;
    // The names of the action's dimensions: x, y, z, roll, pitch, yaw, gripper.
    static const char* dimension_name(int k);

    // One frame: `image` any size (resized as the processor does), `state` a fresh or reused
    // state whose hook acts on every position. `key` chooses the norm_stats entry.
    OpenVlaStep act(model::EngineState& state, const RgbImage& image, const std::string& instruction,
                    const std::string& key) const;
    // The same from a frame's prompt_inputs: one forward over them, then the 7 tokens decoded.
    OpenVlaStep decode(model::EngineState& state, const std::vector<float>& inputs, const std::string& key) const;

private:
    model::Checkpoint ck_;
    model::Engine engine_;
    vision::OpenVlaVision vision_;
    model::ActionTokenizer actions_;
    int threads_;
    OpenVlaOptions options_;
};

}  // namespace interp::vla
