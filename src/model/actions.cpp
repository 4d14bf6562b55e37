#include "src/model/actions.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "src/core/error.h"

namespace interp::model {

ActionTokenizer::ActionTokenizer(int64_t vocab, int bins) : vocab_(vocab), bins_(bins) {
    if (bins < 2 || vocab <= bins) fail("action tokenizer: ", bins, " bins do not fit a vocabulary of ", vocab);
    for (int i = 0; i < bins; ++i) edges_.push_back(-1.0 + 2.0 * i / (bins - 1));
    for (int i = 0; i + 1 < bins; ++i) centres_.push_back(0.5 * (edges_[i] + edges_[i + 1]));
}

ActionTokenizer ActionTokenizer::for_checkpoint(const Checkpoint& ck) {
    if (ck.tokenizer().available()) return ActionTokenizer(ck.tokenizer().size());
    const auto& raw = ck.config().raw;
    if (raw.contains("pad_token_id") && raw["pad_token_id"].is_number_integer())
        return ActionTokenizer(raw["pad_token_id"].get<int64_t>());
    fail(ck.dir(), ": cannot tell the unpadded vocabulary size (no tokenizer.model, no pad_token_id in config.json)");
}

int64_t ActionTokenizer::token_of(double value) const {
    value = std::clamp(value, -1.0, 1.0);
    // numpy.digitize: the number of edges <= value, 1..bins.
    const int64_t digit = std::upper_bound(edges_.begin(), edges_.end(), value) - edges_.begin();
    return vocab_ - digit;
}

int64_t ActionTokenizer::bin_of(int64_t token) const {
    return std::clamp<int64_t>(vocab_ - token - 1, 0, static_cast<int64_t>(centres_.size()) - 1);
}

double ActionTokenizer::value_of(int64_t token) const { return centres_[bin_of(token)]; }

ActionStats action_stats(const Checkpoint& ck, const std::string& dataset) {
    const std::string where = ck.dir() + "/config.json";
    const auto& raw = ck.config().raw;
    if (!raw.contains("norm_stats") || !raw["norm_stats"].is_object() || raw["norm_stats"].empty())
        fail(where, ": no 'norm_stats' (an OpenVLA config holds them per dataset)");
    const auto& all = raw["norm_stats"];
    std::string key = dataset;
    if (key.empty()) {
        if (all.size() != 1) {
            std::string names;
            for (const auto& [k, v] : all.items()) names += (names.empty() ? "" : ", ") + k;
            fail(where, ": norm_stats has several datasets (", names, "): choose one with --unnorm-key KEY");
        }
        key = all.begin().key();
    }
    if (!all.contains(key)) {
        std::string names;
        for (const auto& [k, v] : all.items()) names += (names.empty() ? "" : ", ") + k;
        fail(where, ": norm_stats has no dataset '", key, "' (it has ", names, ")");
    }
    const auto& a = all[key].value("action", nlohmann::json());
    if (!a.contains("q01") || !a.contains("q99")) fail(where, ": norm_stats['", key, "']['action'] lacks q01/q99");
    ActionStats s;
    const std::string at = cat(where, ": norm_stats['", key, "']['action']");
    try {
        s.q01 = a["q01"].get<std::vector<double>>();
        s.q99 = a["q99"].get<std::vector<double>>();
        s.mask = a.contains("mask") ? a["mask"].get<std::vector<bool>>() : std::vector<bool>(s.q01.size(), true);
    } catch (const nlohmann::json::exception&) {
        fail(at, ": q01 and q99 must be lists of numbers, mask a list of true/false");
    }
    for (size_t i = 0; i < s.q01.size() && i < s.q99.size(); ++i)
        if (!std::isfinite(s.q01[i]) || !std::isfinite(s.q99[i]) || s.q01[i] > s.q99[i])
            fail(at, ": q01[", i, "] and q99[", i, "] must be finite numbers with q01 <= q99");
    if (s.q99.size() != s.q01.size() || s.mask.size() != s.q01.size())
        fail(where, ": norm_stats['", key, "']['action']: q01, q99 and mask differ in length");
    return s;
}

std::vector<double> unnormalize_action(const std::vector<double>& a, const ActionStats& s) {
    if (a.size() != s.q01.size()) fail("action: ", a.size(), " dimensions, the statistics have ", s.q01.size());
    std::vector<double> out(a.size());
    for (size_t i = 0; i < a.size(); ++i)
        out[i] = s.mask[i] ? 0.5 * (a[i] + 1.0) * (s.q99[i] - s.q01[i]) + s.q01[i] : a[i];
    return out;
}

int64_t decode_greedy(const float* logits, const std::vector<int64_t>& tokens) {
    if (tokens.empty()) fail("decode: the token set is empty");
    int64_t best = tokens[0];
    for (int64_t t : tokens)
        if (logits[t] > logits[best]) best = t;
    return best;
}

double decode_expected(const float* logits, const std::vector<int64_t>& tokens, const std::vector<double>& values) {
    if (tokens.empty() || tokens.size() != values.size()) fail("decode: need one value per token of a non-empty set");
    double m = -std::numeric_limits<double>::infinity(), sum = 0, expected = 0;
    for (int64_t t : tokens) m = std::max(m, double(logits[t]));
    for (size_t i = 0; i < tokens.size(); ++i) {
        const double w = std::exp(double(logits[tokens[i]]) - m);
        sum += w;
        expected += w * values[i];
    }
    return expected / sum;
}

}  // namespace interp::model
