#include "src/model/synth-corpus.h"

#include <algorithm>
#include <cmath>
#include <random>

namespace interp::model {

namespace {

const std::vector<std::string> kMotion = {"up", "down", "left", "right", "forward", "backward"};
const std::vector<std::string> kHeight = {"lift", "raise", "lower", "high", "low", "above", "below", "height", "top"};
const std::vector<std::string> kSpeed = {"fast", "slow", "quickly", "slowly", "speed", "quick", "rapid", "careful"};
const std::vector<std::string> kGripper = {"open", "close", "grasp", "release", "grip", "gripper", "hold", "drop"};
const std::vector<std::string> kColours = {"red", "green", "blue", "yellow", "black", "white", "orange", "purple"};
const std::vector<std::string> kObjects = {"cube", "block", "bowl", "plate", "basket", "mug", "bottle", "box",
                                           "ketchup", "milk", "butter", "sauce", "pot", "ramekin", "cookie"};
const std::vector<std::string> kPlaces = {"table", "drawer", "cabinet", "shelf", "stove", "rack", "tray", "microwave"};
const std::vector<std::string> kVerbs = {"put", "place", "pick", "push", "pull", "move", "stack", "turn", "set", "bring"};
const std::vector<std::string> kPreps = {"on", "in", "into", "onto", "next to", "between", "near", "behind",
                                         "in front of", "on top of"};

}  // namespace

const std::vector<std::string>& synth_concept_words() {
    static const std::vector<std::string> words = [] {
        std::vector<std::string> w;
        for (const auto* list : {&kMotion, &kHeight, &kSpeed, &kGripper}) w.insert(w.end(), list->begin(), list->end());
        return w;
    }();
    return words;
}

std::vector<std::string> synth_corpus(int64_t vocab_size, uint64_t seed) {
    std::mt19937_64 rng(seed ^ 0x636f72707573ull);  // "corpus"
    auto pick = [&](const std::vector<std::string>& v) -> const std::string& {
        return v[std::uniform_int_distribution<size_t>(0, v.size() - 1)(rng)];
    };

    // Pseudo-words from syllables; BPE learns their frequent fragments as pieces.
    const std::vector<std::string> onsets = {"b", "c", "d", "f", "g", "h", "j", "k", "l", "m", "n", "p", "r",
                                             "s", "t", "v", "w", "z", "br", "cl", "dr", "fl", "gr", "pl",
                                             "st", "tr", "sh", "ch", "th", "qu", "sp", "sk", "sn", "pr"};
    const std::vector<std::string> vowels = {"a", "e", "i", "o", "u", "ai", "ea", "ou", "io", "y", "ee", "oo"};
    const std::vector<std::string> codas = {"", "", "", "n", "r", "s", "t", "l", "m", "ck", "nd", "st", "ng", "x"};
    const size_t n_words = static_cast<size_t>(std::max<int64_t>(500, vocab_size * 2));
    std::vector<std::string> lexicon;
    lexicon.reserve(n_words);
    for (size_t i = 0; i < n_words; ++i) {
        std::string w;
        int syllables = 1 + static_cast<int>(rng() % 4);
        for (int s = 0; s < syllables; ++s) w += pick(onsets) + pick(vowels) + pick(codas);
        lexicon.push_back(std::move(w));
    }
    // Zipf-like frequencies: word rank r drawn with probability ~ 1/(r+10).
    std::vector<double> weights(n_words);
    for (size_t r = 0; r < n_words; ++r) weights[r] = 1.0 / (r + 10.0);
    std::discrete_distribution<size_t> zipf(weights.begin(), weights.end());

    const size_t n_lines = static_cast<size_t>(std::max<int64_t>(3000, vocab_size * 2));
    std::vector<std::string> lines;
    lines.reserve(n_lines);
    for (size_t i = 0; i < n_lines; ++i) {
        std::string line;
        switch (rng() % 6) {
            case 0:
                line = pick(kVerbs) + " the " + pick(kColours) + " " + pick(kObjects) + " " + pick(kPreps) + " the " +
                       pick(kPlaces);
                break;
            case 1:
                line = "move the arm " + pick(kMotion) + " and then " + pick(kMotion) + " " + pick(kSpeed);
                break;
            case 2:
                line = "In: What action should the robot take to " + pick(kVerbs) + " the " + pick(kObjects) + " " +
                       pick(kPreps) + " the " + pick(kPlaces) + "?";
                break;
            case 3:
                line = pick(kGripper) + " the " + pick(kGripper) + ", " + pick(kHeight) + " it " + pick(kMotion) +
                       " " + pick(kSpeed);
                break;
            default:
                for (int w = 0, n = 4 + static_cast<int>(rng() % 10); w < n; ++w) {
                    if (w) line += ' ';
                    line += (rng() % 8 == 0) ? pick(synth_concept_words()) : lexicon[zipf(rng)];
                }
                if (rng() % 4 == 0) line[0] = static_cast<char>(std::toupper(line[0]));
                line += (rng() % 3 == 0) ? "." : "";
        }
        lines.push_back(std::move(line));
    }
    return lines;
}

}  // namespace interp::model
