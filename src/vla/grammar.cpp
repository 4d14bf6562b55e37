// The action phrase: its slots, their soft labels and the command their probabilities mean.
#include "src/vla/grammar.h"

#include <algorithm>
#include <cmath>

#include "src/core/error.h"

namespace interp::vla {

namespace {

const Slot* find_slot(const Grammar& g, const std::string& name) {
    for (const Slot& s : g.slots)
        if (s.name == name) return &s;
    return nullptr;
}

double expectation(const std::vector<double>& p, const std::vector<double>& values) {
    double e = 0;
    for (size_t i = 0; i < p.size(); ++i) e += p[i] * values[i];
    return e;
}

// The index of the word whose value is `value` (the labels are built on the standard values).
size_t word_with(const Slot& s, double value, const char* what) {
    for (size_t i = 0; i < s.values.size(); ++i)
        if (s.values[i] == value) return i;
    fail("grammar: slot '", s.name, "' has no ", what, " word");
}

constexpr const char* kAxes[3] = {"x", "y", "z"};

}  // namespace

Grammar Grammar::standard(double v_fast, double v_slow) {
    Grammar g;
    g.slots = {{"z", {"up", "down", "hold"}, {1, -1, 0}},
               {"x", {"forward", "backward", "hold"}, {1, -1, 0}},
               {"y", {"left", "right", "hold"}, {1, -1, 0}},
               {"speed", {"fast", "slow"}, {v_fast, v_slow}},
               {"gripper", {"open", "close"}, {-1, 1}}};
    return g;
}

std::vector<std::string> Grammar::words() const {
    std::vector<std::string> out;
    for (const Slot& s : slots)
        for (const std::string& w : s.words)
            if (std::find(out.begin(), out.end(), w) == out.end()) out.push_back(w);
    out.push_back(separator);
    return out;
}

nlohmann::ordered_json Grammar::to_json() const {
    nlohmann::ordered_json j = {{"separator", separator}, {"slots", nlohmann::ordered_json::array()}};
    for (const Slot& s : slots) j["slots"].push_back({{"name", s.name}, {"words", s.words}, {"values", s.values}});
    return j;
}

Grammar Grammar::from_json(const nlohmann::json& j, const std::string& where) {
    if (!j.is_object()) fail(where, ": expected an object");
    Grammar g;
    if (!j.contains("separator") || !j["separator"].is_string() || j["separator"].get<std::string>().empty())
        fail(where, ".separator: expected a word");
    g.separator = j["separator"].get<std::string>();
    if (!j.contains("slots") || !j["slots"].is_array()) fail(where, ".slots: expected an array");
    for (size_t i = 0; i < j["slots"].size(); ++i) {
        const auto& s = j["slots"][i];
        const std::string at = cat(where, ".slots[", i, "]");
        Slot slot;
        try {
            slot.name = s.at("name").get<std::string>();
            slot.words = s.at("words").get<std::vector<std::string>>();
            slot.values = s.at("values").get<std::vector<double>>();
        } catch (const nlohmann::json::exception&) {
            fail(at, ": expected {\"name\": text, \"words\": [text...], \"values\": [number...]}");
        }
        if (slot.words.size() < 2 || slot.words.size() != slot.values.size())
            fail(at, ": expected at least two words and one value per word");
        for (double v : slot.values)
            if (!std::isfinite(v) || std::fabs(v) > 1e3) fail(at, ".values: expected finite numbers in [-1000, 1000]");
        g.slots.push_back(std::move(slot));
    }
    for (const char* name : {"z", "x", "y", "speed", "gripper"})
        if (!find_slot(g, name)) fail(where, ".slots: no slot '", name, "'");
    return g;
}

std::vector<SlotLabel> action_labels(const Grammar& g, const sim::Action& a) {
    const Slot& speed = *find_slot(g, "speed");
    const double v_fast = *std::max_element(speed.values.begin(), speed.values.end());
    const double v_slow = *std::min_element(speed.values.begin(), speed.values.end());
    const double delta[3] = {a.dx, a.dy, a.dz};
    const double m = std::max({std::fabs(a.dx), std::fabs(a.dy), std::fabs(a.dz)});
    const double p_fast = v_fast > v_slow ? std::clamp((m - v_slow) / (v_fast - v_slow), 0.0, 1.0) : 1.0;
    const double v = p_fast * v_fast + (1 - p_fast) * v_slow;
    std::vector<SlotLabel> labels;
    for (const Slot& s : g.slots) {
        SlotLabel label(s.words.size(), 0.0);
        if (&s == &speed) {
            label[word_with(s, v_fast, "fast")] += p_fast;
            label[word_with(s, v_slow, "slow")] += 1 - p_fast;
        } else if (s.name == "gripper") {
            const double p_close = std::clamp((a.gripper + 1) / 2, 0.0, 1.0);
            label[word_with(s, 1, "close")] = p_close;
            label[word_with(s, -1, "open")] = 1 - p_close;
        } else {
            const int axis = static_cast<int>(std::find(kAxes, kAxes + 3, s.name) - kAxes);
            if (axis == 3) fail("grammar: unknown slot '", s.name, "'");
            const double r = std::clamp(delta[axis] / v, -1.0, 1.0);
            label[word_with(s, r >= 0 ? 1 : -1, r >= 0 ? "positive" : "negative")] = std::fabs(r);
            label[word_with(s, 0, "hold")] += 1 - std::fabs(r);
        }
        labels.push_back(std::move(label));
    }
    return labels;
}

int64_t label_word(const SlotLabel& label) {
    return std::max_element(label.begin(), label.end()) - label.begin();
}

sim::Action action_from_probabilities(const Grammar& g, const std::vector<std::vector<double>>& p) {
    if (p.size() != g.slots.size()) fail("grammar: ", p.size(), " slot distributions for ", g.slots.size(), " slots");
    double v = 0;
    for (size_t s = 0; s < g.slots.size(); ++s)
        if (g.slots[s].name == "speed") v = expectation(p[s], g.slots[s].values);
    sim::Action a;
    for (size_t s = 0; s < g.slots.size(); ++s) {
        const Slot& slot = g.slots[s];
        const double e = expectation(p[s], slot.values);
        if (slot.name == "x") a.dx = v * e;
        else if (slot.name == "y") a.dy = v * e;
        else if (slot.name == "z") a.dz = v * e;
        else if (slot.name == "gripper") a.gripper = e;
    }
    return a;
}

}  // namespace interp::vla
