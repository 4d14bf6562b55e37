// The embedded VLA's action language: the policy says each action as a fixed-format phrase of
// five words, one slot after the other, each slot's words its only choices (language motions, as
// RT-H labels them):
//   z: up | down | hold      x: forward | backward | hold      y: left | right | hold
//   speed: fast | slow       gripper: open | close
// "forward" is +x (away from the robot's base), "left" +y, "up" +z.
//
// The continuous command is the expectation over each slot's words, the slot's logits softmaxed
// over its own words only: v = p(fast) v_fast + p(slow) v_slow, Δz = v (p(up) - p(down)), and so
// on, gripper = p(close) - p(open). A neuron that raises the logit of "up" therefore raises Δz
// smoothly, which is what a feedback controller needs. Training targets are soft labels chosen so
// that this expectation gives back the expert's action exactly (within v_fast per axis).
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "src/sim/env.h"

namespace interp::vla {

struct Slot {
    std::string name;                // "z", "x", "y", "speed", "gripper"
    std::vector<std::string> words;  // without the leading "▁"
    std::vector<double> values;      // per word: the axis sign, the speed (m/step) or the gripper command
};

struct Grammar {
    std::vector<Slot> slots;         // z, x, y, speed, gripper, in the phrase's order
    std::string separator = "act:";  // the word between the instruction and the phrase

    // The phrase grammar above with the expert's two speeds.
    static Grammar standard(double v_fast, double v_slow);

    // Every word the vocabulary must hold as one piece: the slots' words and the separator.
    std::vector<std::string> words() const;

    // config.json's "grammar" object; from_json throws Error naming `where` and the field at fault.
    nlohmann::ordered_json to_json() const;
    static Grammar from_json(const nlohmann::json& j, const std::string& where);
};

// One slot's target: a probability per word of the slot (summing to 1).
using SlotLabel = std::vector<double>;

// The soft labels for an action (one per slot, in order). With m the largest |Δ| over the axes,
// p(fast) = clamp((m - v_slow) / (v_fast - v_slow), 0, 1) and v the speed that gives; each axis
// then puts |Δ|/v (clamped to 1) on its signed word and the rest on "hold"; the gripper puts
// (g + 1) / 2 on "close".
std::vector<SlotLabel> action_labels(const Grammar& grammar, const sim::Action& action);

// The word a slot's label says most (the first of equals): the word fed back during training.
int64_t label_word(const SlotLabel& label);

// The command the slots' probabilities mean (each `probabilities[s]` over slot s's words).
sim::Action action_from_probabilities(const Grammar& grammar, const std::vector<std::vector<double>>& probabilities);

}  // namespace interp::vla
