// interp forward: run the model (src/model/engine.h) on ids or text, optionally steering a neuron
// set, and write the logits of every position (and the recorded activations) as safetensors.
#include <cstdio>
#include <cstring>

#include "interp/neuron-hook.h"
#include "src/cli/args.h"
#include "src/cli/commands.h"
#include "src/cli/table.h"
#include "src/core/error.h"
#include "src/core/json-file.h"
#include "src/core/safetensors.h"
#include "src/model/engine.h"
#include "src/model/ffn-hook.h"
#include "src/model/generate.h"

namespace interp::cli {

namespace {

struct Options {
    std::string model, ids, text, set, mode = "replace", out;
    float alpha = 0;
    bool record = false;
    int generate = 0, threads = 0;
};

// `text` tokenized after a BOS.
std::vector<int64_t> text_tokens(const model::Checkpoint& ck, const std::string& text) {
    std::vector<int64_t> tokens = ck.tokenizer().encode(text);
    tokens.insert(tokens.begin(), ck.tokenizer().bos_id());
    return tokens;
}

// The logits (F32 [T, V]) and, with --record, the recorded activations, as one safetensors file.
void write_logits(const Options& o, const model::Checkpoint& ck, const std::vector<int64_t>& tokens, const std::vector<float>& logits,
                  const model::EngineState& state) {
    SafetensorsWriter w;
    w.set_metadata("schema", "interp.forward/1");
    w.set_metadata("fingerprint", ck.fingerprint());
    w.set_metadata("ids", nlohmann::json(tokens).dump());
    w.set_metadata("hook", o.set.empty() ? "none" : cat(o.mode, " alpha=", o.alpha, " set=", o.set));
    w.add("logits", DType::F32, {static_cast<int64_t>(tokens.size()), ck.lm_head().rows()},
          [&](uint8_t* dst) { std::memcpy(dst, logits.data(), logits.size() * 4); });
    if (o.record)
        w.add("recorded", DType::F32, {static_cast<int64_t>(state.recorded.size())},
              [&](uint8_t* dst) { std::memcpy(dst, state.recorded.data(), state.recorded.size() * 4); });
    w.write(o.out);
}

// The most likely next tokens after the last position, and the recorded activations.
void print_next_tokens(const Options& o, const model::Checkpoint& ck, int64_t positions, const std::vector<float>& last,
                       const model::EngineState& state) {
    std::printf("%lld positions%s; next token after the last:\n", static_cast<long long>(positions),
                o.set.empty() ? "" : cat(", hook ", o.mode, " alpha ", o.alpha, " on ", state.hook.neurons.size(), " neurons").c_str());
    for (const model::TokenProbability& t : model::logits_top(last.data(), static_cast<int64_t>(last.size()), 5))
        std::printf("  %7lld  %s %.4f\n", static_cast<long long>(t.id), pad(visible_piece(ck.tokenizer().piece(t.id)), 16).c_str(),
                    t.probability);
    if (o.record) {
        std::printf("recorded activations:");
        for (float r : state.recorded) std::printf(" %.4g", r);
        std::printf("\n");
    }
}

void run(const Options& o) {
    if (o.ids.empty() && o.text.empty()) usage_fail("forward", "give --ids or --text");
    if (o.record && o.set.empty()) usage_fail("--record", "needs --set (the neurons to record)");
    std::vector<int64_t> tokens = parse_integers("--ids", o.ids);  // bad usage is found before the model loads
    model::Checkpoint ck(o.model);
    if (!o.text.empty()) tokens = text_tokens(ck, o.text);
    model::Engine engine(ck, o.threads);
    model::EngineState state = engine.new_state();
    if (!o.set.empty()) state.hook = model::ffn_hook_make(neuron_set_ids(neuron_set_read(o.set), o.set, ck), *model::hook_mode_from_name(o.mode), o.alpha, o.record);
    const std::vector<float> logits = engine.forward(state, tokens);
    if (!o.out.empty()) write_logits(o, ck, tokens, logits, state);

    const std::vector<float> last(logits.end() - ck.lm_head().rows(), logits.end());
    print_next_tokens(o, ck, static_cast<int64_t>(tokens.size()), last, state);
    if (o.generate > 0) {
        const std::vector<int64_t> generated = model::generate_greedy(engine, state, last, o.generate);
        std::printf("greedy continuation: %s\n", visible_piece(ck.tokenizer().decode(generated)).c_str());
    }
    if (!o.out.empty()) std::printf("wrote %s\n", o.out.c_str());
}

}  // namespace

void add_forward_command(CLI::App& app) {
    auto* cmd = app.add_subcommand("forward", "Run the model on token ids or text, optionally steering a neuron set, "
                                              "and write every position's logits");
    static Options o;
    cmd->add_option("MODEL_DIR", o.model, "Checkpoint folder")->required();
    auto* ids = cmd->add_option("--ids", o.ids, "Comma-separated token ids (include BOS yourself)");
    cmd->add_option("--text", o.text, "Text, tokenized with the model's tokenizer after a BOS")->excludes(ids);
    cmd->add_option("--set", o.set, "Neuron set (interp.neuron_set/1) whose neurons the hook acts on");
    cmd->add_option("--mode", o.mode, "What the hook does to each neuron's activation m: replace (m = alpha), add, scale")
        ->check(CLI::IsMember({"replace", "add", "scale"}))
        ->capture_default_str();
    cmd->add_option("--alpha", o.alpha, "The hook's coefficient, the same for every neuron of the set")->capture_default_str();
    cmd->add_flag("--record", o.record, "Also write the set's activations at the last position, before the hook");
    cmd->add_option("-o,--out", o.out, "Write logits (F32 [T, V]) and recordings here (safetensors)");
    cmd->add_option("--generate", o.generate, "Print this many greedy continuation tokens");
    cmd->add_option("--threads", o.threads, "Threads (default: every core)");
    cmd->callback([] { run(o); });
}

}  // namespace interp::cli
