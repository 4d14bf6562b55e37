// interp attribute: each FFN neuron's direct contribution to one token's logit at one position of
// a text (interp/attribution.h), ranked, with the measured effect of zeroing the strongest beside
// the linear estimate; printed as tables and written as interp.attribution/1. Parsing and
// printing only.
#include <cmath>
#include <cstdio>

#include "interp/attribution.h"
#include "interp/neuron-hook.h"
#include "interp/neuron-set.h"
#include "src/cli/args.h"
#include "src/cli/commands.h"
#include "src/cli/table.h"
#include "src/core/error.h"
#include "src/core/json-file.h"
#include "src/core/provenance.h"
#include "src/model/ffn-hook.h"

namespace interp::cli {

namespace {

struct Options {
    std::string model, text, token, set, mode = "replace", out;
    int64_t position = -1, token_id = -1;
    float alpha = 0;
    AttributionParams params;
    int threads = 2;
};

std::string fixed(double v, int digits) {
    char buf[48];
    std::snprintf(buf, sizeof buf, "%+.*f", digits, v);
    return buf;
}

void print_list(const char* title, const std::vector<NeuronContribution>& list, const model::Checkpoint& ck) {
    std::printf("\n%s\n", title);
    std::vector<std::vector<std::string>> table = {{"rank", "neuron", "activation", "logit/unit", "contribution", "zeroed: Δlogit"}};
    for (size_t r = 0; r < list.size(); ++r) {
        const NeuronContribution& n = list[r];
        table.push_back({cat(r + 1), cat("L", n.id.layer, ":", n.id.index), fixed(n.activation, 4), fixed(n.per_unit, 4),
                         fixed(n.contribution, 4), n.ablated ? fixed(n.ablation, 4) : ""});
    }
    print_aligned(table, 2);
}

nlohmann::ordered_json list_json(const std::vector<NeuronContribution>& list) {
    nlohmann::ordered_json out = nlohmann::ordered_json::array();
    for (const NeuronContribution& n : list) {
        nlohmann::ordered_json j = {{"layer", n.id.layer}, {"index", n.id.index}, {"activation", n.activation},
                                    {"logit_per_unit", n.per_unit}, {"contribution", n.contribution}};
        if (n.ablated) j["zeroed_delta_logit"] = n.ablation;
        out.push_back(std::move(j));
    }
    return out;
}

void run(const Options& o) {
    const model::Checkpoint ck(o.model);
    if (!ck.tokenizer().available()) fail(o.model, ": has no tokenizer.model: attribute needs it to read --text");
    const model::Engine engine(ck, o.threads);
    std::vector<int64_t> ids = ck.tokenizer().encode(o.text);
    ids.insert(ids.begin(), ck.tokenizer().bos_id());
    const int64_t position = o.position < 0 ? static_cast<int64_t>(ids.size()) - 1 : o.position;
    int64_t token = o.token_id;
    if (!o.token.empty()) {
        const auto id = ck.tokenizer().find_word(o.token);
        if (!id) fail("--token: '", o.token, "' is not one piece of ", o.model, "'s vocabulary (give --token-id N)");
        token = *id;
    }
    model::FfnHook hook;
    if (!o.set.empty()) {
        const auto mode = model::hook_mode_from_name(o.mode);
        if (!mode) usage_fail("--mode", "'", o.mode, "' is not replace, add or scale");
        hook = model::ffn_hook_make(neuron_set_ids(neuron_set_read(o.set), o.set, ck), *mode, o.alpha);
    }
    const Attribution a = attribute_tokens(engine, ids, position, token, hook, o.params);

    std::printf("%zu tokens; position %lld (%s), token %lld (%s): logit %.4f, final-norm scale s = %.5f\n", ids.size(),
                static_cast<long long>(position), visible_piece(ck.tokenizer().piece(ids[position])).c_str(),
                static_cast<long long>(a.token), visible_piece(ck.tokenizer().piece(a.token)).c_str(), a.logit, a.norm_scale);
    std::printf("FFN neurons' direct contributions sum to %+.4f (the rest of the logit: embedding, attention, biases)\n", a.ffn_total);
    std::vector<std::vector<std::string>> layers = {{"layer", "sum of its neurons"}};
    for (size_t l = 0; l < a.layer_sums.size(); ++l) layers.push_back({cat(l), fixed(a.layer_sums[l], 4)});
    std::printf("\nper layer\n");
    print_aligned(layers, 2);
    print_list("promoting the token (contribution = activation × logit/unit, the norm's scale held at s)", a.promoters, ck);
    print_list("suppressing it", a.suppressors, ck);
    if (a.ablated > 0)
        std::printf("\nzeroing %lld neurons (every position, one forward pass each): the change has the estimate's sign for %.0f%%; "
                    "Spearman's rank correlation with the estimate %.3f\n",
                    static_cast<long long>(a.ablated), 100 * a.sign_agreement, a.rank_correlation);
    if (o.out.empty()) return;
    nlohmann::ordered_json layer_sums = a.layer_sums;
    json_write_file(o.out, {{"schema", "interp.attribution/1"},
                            {"provenance", provenance_json(this_run())},
                            {"model", {{"dir", ck.dir()}, {"fingerprint", ck.fingerprint()}}},
                            {"text", o.text},
                            {"ids", ids},
                            {"position", position},
                            {"token", a.token},
                            {"piece", ck.tokenizer().piece(a.token)},
                            {"logit", a.logit},
                            {"norm_scale", a.norm_scale},
                            {"linearisation", "contribution = m(P) * s * (W_U[t] * g) . v, s = 1/sqrt(mean(x_P^2) + eps) held at "
                                              "the value the model computed"},
                            {"hook", o.set.empty() ? "none" : cat(o.mode, " alpha=", o.alpha, " set=", o.set)},
                            {"ffn_total", a.ffn_total},
                            {"layer_sums", layer_sums},
                            {"promoters", list_json(a.promoters)},
                            {"suppressors", list_json(a.suppressors)},
                            {"ablation", {{"neurons", a.ablated}, {"sign_agreement", a.sign_agreement}, {"rank_correlation", a.rank_correlation}}}});
    std::printf("\nwrote %s\n", o.out.c_str());
}

}  // namespace

void add_attribute_command(CLI::App& app) {
    auto* cmd = app.add_subcommand("attribute", "Each FFN neuron's direct contribution to a token's logit at one position of a "
                                                "text, ranked, with the measured effect of zeroing the strongest");
    static Options o;
    cmd->add_option("model", o.model, "Checkpoint folder")->required();
    cmd->add_option("--text", o.text, "The text (a BOS is put before it)")->required();
    cmd->add_option("--position", o.position, "The position attributed, 0 being the BOS (default: the last)");
    auto* word = cmd->add_option("--token", o.token, "The token whose logit is attributed, as a word (default: the one ranked first)");
    cmd->add_option("--token-id", o.token_id, "The same, as a token id")->excludes(word);
    cmd->add_option("--set", o.set, "Run with this neuron set's activations hooked (interp.neuron_set/1)");
    cmd->add_option("--mode", o.mode, "The hook's mode: replace (add and scale cannot also zero a neuron)")->capture_default_str();
    cmd->add_option("--alpha", o.alpha, "The hook's value")->capture_default_str();
    cmd->add_option("--top", o.params.top, "Neurons listed at each end")->capture_default_str()->check(CLI::PositiveNumber);
    cmd->add_option("--ablate", o.params.ablate, "Of those, the strongest zeroed and measured (one forward pass each)")
        ->capture_default_str()
        ->check(CLI::NonNegativeNumber);
    cmd->add_option("--threads", o.threads, "Threads of the forward pass")->capture_default_str()->check(CLI::PositiveNumber);
    cmd->add_option("-o,--out", o.out, "Write the attribution here (interp.attribution/1 JSON)");
    cmd->footer("\nExamples:\n"
                "  interp attribute models/minivla --text \"move the arm up\" --token up\n"
                "  interp attribute MODEL --text \"the robot lifts the cup\" --position 4 --set set.json --alpha 5 --out a.json\n"
                "\nA neuron's contribution is its activation times its value vector's logit for the token, through the final\n"
                "RMSNorm with its scale held at the value the model computed at that position (the norm linearised there):\n"
                "the FFN neurons' contributions and the rest (embedding, attention) then sum to the logit exactly. Zeroing a\n"
                "neuron measures its whole effect, the indirect part through later layers and the norm included.\n");
    cmd->callback([] { run(o); });
}

}  // namespace interp::cli
