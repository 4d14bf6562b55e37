// The one reader of activation evidence (interp.evidence/1, written by steer/evidence.h for a
// policy's episodes and interp/text-evidence.h for a text model's lines): the report's neuron
// pages and the workbench's Evidence tab read it through here. Every field is checked, and a
// fault is one line naming the file and the field ("e.json: episodes[0]: its series have
// different lengths").
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "src/core/provenance.h"
#include "src/model/neuron-id.h"
#include "src/vla/policy-model.h"

namespace interp::steer {

struct EvidenceStep {
    size_t episode = 0, step = 0;  // step: the control step
    double activation = 0;
    std::vector<std::string> phrase;
    std::string task;
};

// A text evidence's top context: the token at `position` of line `line`, and the line with that
// token marked «like this».
struct TextContext {
    size_t line = 0, position = 0;
    std::string piece, context;
    double activation = 0;
};

struct NeuronEvidence {
    model::NeuronId id;
    std::string word;
    double mean = 0, std = 0, min = 0, max = 0;
    std::vector<double> edges;     // bins + 1
    std::vector<int64_t> counts;   // bins
    // Pearson's r with the command on x, y, z, the height and the speed; NaN where the series was
    // constant (the file's null).
    std::array<double, 5> correlation{};
    // Where the word is one of the policy's x, y or z slot words: that axis (0, 1, 2; -1 if not),
    // the word's sign on it, and axis_sign × r(command on the axis): positive when the neuron's
    // activation rises as the policy commands its word's direction (NaN: the command never varied
    // along it).
    int axis = -1;
    double axis_sign = 0, axis_correlation = 0;
    std::vector<EvidenceStep> top_steps;
    std::vector<TextContext> top_contexts;  // text evidence
};

// A neuron "moves with its word" when its axis correlation reaches this (the report's second
// opinion beside purity).
inline constexpr double kMovesWithWord = 0.3;
// Whether `n` moves with its word; nullopt when that cannot be told: its word is on no axis, or
// the command (or the activation) never varied along it.
std::optional<bool> moves_with_word(const NeuronEvidence& n);

inline constexpr std::array<const char*, 5> kEvidenceCorrelations = {"command_x", "command_y", "command_z", "height", "speed"};

struct EvidenceEpisode {
    std::string task_name, instruction;
    uint64_t seed = 0;
    bool success = false;
    // The control step of each series' first entry: 0, or OpenVLA's first after LIBERO's wait
    // steps, which do not ask the model and are not recorded. Entry t is control step first_step + t.
    size_t first_step = 0;
    std::vector<std::vector<std::string>> phrase;
    std::vector<std::array<double, 3>> command_m;
    std::vector<double> height_m, speed_cm_s;
    std::vector<std::vector<double>> activations;  // [step][neuron]
    bool has_step(size_t step) const { return step >= first_step && step - first_step < height_m.size(); }
};

struct Evidence {
    bool text = false;  // "kind": "text" (interp evidence MODEL --text-file): contexts, no episodes
    std::string path;
    std::string fingerprint;  // of the policy (or, for text, the model) it was made with
    std::optional<vla::OpenVlaOptions> openvla;  // an OpenVLA policy's options, to run its episodes again
    std::string suite;       // its name
    std::string suite_file;  // its file, when it was not a shipped suite ("" otherwise)
    Provenance provenance;
    std::vector<NeuronEvidence> neurons;
    std::vector<EvidenceEpisode> episodes;
    // The index of `id` among neurons, or -1.
    int find(const model::NeuronId& id) const;
};

Evidence evidence_read(const std::string& path);

}  // namespace interp::steer
