// Steering controllers: at every execution step, what a controller observes (the concept's value
// and target, the neuron set's pre-intervention activations at the previous forward pass, the
// step) becomes one steering coefficient alpha per neuron of the set, which the FFN hook writes in
// place of those neurons' activations for the next forward pass (CTRL-STEER, docs/DESIGN.md, pipeline stage 5).
//
//   none     no intervention: the hook is off
//   static   alpha = C for every neuron, every step (Haon et al.'s open loop)
//   pid      e = c* - c, alpha = K_P e + K_I sum(e over the last `window` steps) + K_D (e - e_prev),
//            clamped to [lo, hi], one scalar for every neuron; at the first step e_prev = e
//   rl       a trained PPO controller (steer/rl.h), a per-neuron alpha
//
// A controller holds one episode's state (the error history, the previous alpha) and is reset
// between episodes; it is never shared between threads.
#pragma once

#include <deque>
#include <memory>
#include <span>
#include <string>

namespace interp::steer {

struct ControlInput {
    double value = 0;                     // c_t: the concept's value now
    double target = 0;                    // c*
    std::span<const float> activations;   // the set's activations at the last forward, before the hook acted
    int step = 0;                         // execution step, 0 at the first step after the warm-up
    int horizon = 1;                      // T: execution steps at most
};

class Controller {
public:
    virtual ~Controller() = default;
    // Forget the episode: the next call is step 0 of a new one.
    virtual void reset() = 0;
    // Writes alpha per neuron (alpha.size() == input.activations.size()); false: steer nothing
    // this step (alpha untouched).
    virtual bool control(const ControlInput& input, std::span<float> alpha) = 0;
    // Told how the episode ended, after its last control call: `last` is what the controller
    // would have observed next (the final state's value, the last forward's activations, the
    // step count); learning controllers take their last reward and bootstrap value here.
    virtual void finish(const ControlInput& /*last*/, bool /*success*/) {}
};

class NoSteering final : public Controller {
public:
    void reset() override {}
    bool control(const ControlInput&, std::span<float>) override { return false; }
};

class StaticController final : public Controller {
public:
    explicit StaticController(double c) : c_(c) {}
    void reset() override {}
    bool control(const ControlInput& input, std::span<float> alpha) override;

private:
    double c_;
};

struct PidParams {
    double kp = 4.0, ki = 0.5, kd = 1.0;  // CTRL-STEER's gains
    double lo = 0.0, hi = 20.0;           // alpha's range
    int window = 20;                      // steps the integral sums over (the paper's control horizon)
};

class PidController final : public Controller {
public:
    explicit PidController(const PidParams& params = {});
    void reset() override;
    bool control(const ControlInput& input, std::span<float> alpha) override;
    // The scalar of the last call, before it was copied to every neuron.
    double last() const { return last_; }

private:
    PidParams p_;
    std::deque<double> errors_;  // the last `window` errors, oldest first
    double last_ = 0;
};

}  // namespace interp::steer
