// interp forward: run the model (src/model/engine.h) on ids or text, optionally steering a neuron
// set, and write the logits of every position (and the recorded activations) as safetensors; or,
// on an OpenVLA checkpoint given --image and --instruction, the action it predicts for that frame
// (src/vla/openvla.h).
#include <cstdio>
#include <cstring>

#include "interp/neuron-hook.h"
#include "src/cli/args.h"
#include "src/cli/commands.h"
#include "src/cli/openvla-options.h"
#include "src/cli/table.h"
#include "src/core/error.h"
#include "src/core/json-file.h"
#include "src/core/provenance.h"
#include "src/core/safetensors.h"
#include "src/model/engine.h"
#include "src/model/ffn-hook.h"
#include "src/model/generate.h"
#include "src/vla/openvla.h"

namespace interp::cli {

namespace {

struct Options {
    std::string model, ids, text, set, mode = "replace", out, image, instruction;
    vla::OpenVlaOptions openvla;
    float alpha = 0;
    bool record = false, json = false;
    int generate = 0, threads = 0;
};

// The hook of --set (checked against the model), or none without it.
model::FfnHook set_hook(const Options& o, const model::Checkpoint& ck, bool record) {
    if (o.set.empty()) return {};
    return model::ffn_hook_make(neuron_set_ids(neuron_set_read(o.set), o.set, ck), *model::hook_mode_from_name(o.mode), o.alpha, record);
}

// One frame through OpenVLA: the 7 action tokens, their bins and the action.
void run_image(const Options& o) {
    if (o.instruction.empty()) usage_fail("--image", "needs --instruction (what the robot is asked to do)");
    if (o.record && o.out.empty()) usage_fail("--record", "with --image writes every FFN activation to --out: give --out F.safetensors");
    const RgbImage image = png_read_rgb(o.image);
    const vla::OpenVlaModel vla(o.model, o.threads, o.openvla);
    const model::Checkpoint& ck = vla.checkpoint();
    model::EngineState state = vla.engine().new_state();
    state.hook = set_hook(o, ck, false);
    state.record_all = o.record;
    const vla::OpenVlaStep step = vla.act(state, image, o.instruction, o.openvla.unnorm_key);
    if (!o.out.empty()) {
        SafetensorsWriter w;
        w.set_metadata("schema", "interp.forward/1");
        w.set_metadata("provenance", provenance_json(this_run()).dump());
        w.set_metadata("fingerprint", ck.fingerprint());
        w.set_metadata("hook", o.set.empty() ? "none" : cat(o.mode, " alpha=", o.alpha, " set=", o.set));
        w.add("action_logits", DType::F32, {vla::kActionDims, ck.lm_head().rows()},
              [&](uint8_t* dst) { std::memcpy(dst, step.action_logits.data(), step.action_logits.size() * 4); });
        if (o.record) {  // [layers, positions, d_ff]: BOS, the patches, the prompt, the 6 tokens fed back
            const int64_t f = ck.config().d_ff, positions = static_cast<int64_t>(state.activations[0].size()) / f;
            w.set_metadata("positions", cat("BOS 0, patches 1-", vla.vision().patches(), ", prompt to ", step.prompt_positions - 1,
                                            ", action tokens fed back ", step.prompt_positions, "-", positions - 1));
            w.add("activations", DType::F32, {ck.config().n_layers, positions, f}, [&](uint8_t* dst) {
                for (const std::vector<float>& layer : state.activations)
                    dst = static_cast<uint8_t*>(std::memcpy(dst, layer.data(), layer.size() * 4)) + layer.size() * 4;
            });
        }
        w.write(o.out);
    }
    if (o.json) {
        nlohmann::ordered_json j = {{"action_tokens", step.tokens}, {"bins", step.bins}, {"normalized", step.normalized},
                                    {"action", step.action}, {"unnorm_key", step.unnorm_key}, {"positions", step.prompt_positions}};
        std::printf("%s\n", j.dump(2).c_str());
        return;
    }
    std::printf("%lld positions (BOS, %lld image patches, %lld prompt tokens)%s; action (norm_stats '%s'):\n",
                static_cast<long long>(step.prompt_positions), static_cast<long long>(vla.vision().patches()),
                static_cast<long long>(step.prompt_positions - 1 - vla.vision().patches()),
                o.set.empty() ? "" : cat(", hook ", o.mode, " alpha ", o.alpha, " on ", state.hook.neurons.size(), " neurons").c_str(),
                step.unnorm_key.c_str());
    const char* names[vla::kActionDims] = {"x", "y", "z", "roll", "pitch", "yaw", "gripper"};
    std::printf("  %-8s %8s %4s %9s %11s\n", "dim", "token", "bin", "value", "action");
    // A token below the action range is a word: OpenVLA's predict_action reads it as the clipped bin
    // all the same, and so does this, but a person should see that the model did not say an action.
    const int64_t first_action = vla.actions().first_token();
    bool words = false;
    for (int k = 0; k < vla::kActionDims; ++k) {
        const bool word = step.tokens[k] < first_action;
        words |= word;
        std::printf("  %-8s %7lld%s %4lld %9.5f %11.6f\n", names[k], static_cast<long long>(step.tokens[k]), word ? "*" : " ",
                    static_cast<long long>(step.bins[k]), step.normalized[k], step.action[k]);
    }
    if (words)
        std::printf("  * not an action token (those are ids %lld and up): read as its clipped bin, as OpenVLA's predict_action does\n",
                    static_cast<long long>(first_action));
    if (!o.out.empty()) std::printf("wrote %s\n", o.out.c_str());
}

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
    w.set_metadata("provenance", provenance_json(this_run()).dump());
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
    if (!o.image.empty()) return run_image(o);
    if (o.ids.empty() && o.text.empty()) usage_fail("forward", "give --ids or --text");
    if (o.record && o.set.empty()) usage_fail("--record", "needs --set (the neurons to record)");
    std::vector<int64_t> tokens = parse_integers("--ids", o.ids);  // bad usage is found before the model loads
    model::Checkpoint ck(o.model);
    if (!o.text.empty()) tokens = text_tokens(ck, o.text);
    model::Engine engine(ck, o.threads);
    model::EngineState state = engine.new_state();
    state.hook = set_hook(o, ck, o.record);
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
    auto* text = cmd->add_option("--text", o.text, "Text, tokenized with the model's tokenizer after a BOS")->excludes(ids);
    cmd->add_option("--set", o.set, "Neuron set (interp.neuron_set/1) whose neurons the hook acts on");
    cmd->add_option("--mode", o.mode, "What the hook does to each neuron's activation m: replace (m = alpha), add, scale")
        ->check(CLI::IsMember({"replace", "add", "scale"}))
        ->capture_default_str();
    cmd->add_option("--alpha", o.alpha, "The hook's coefficient, the same for every neuron of the set")->capture_default_str();
    cmd->add_flag("--record", o.record, "Also write the set's activations at the last position, before the hook "
                                        "(with --image: every FFN activation at every position, to --out)");
    cmd->add_option("-o,--out", o.out, "Write logits (F32 [T, V]) and recordings here (safetensors)")
        ->check(output_path(Output::file));
    auto* generate = cmd->add_option("--generate", o.generate, "Print this many greedy continuation tokens");
    auto* image = cmd->add_option("--image", o.image, "An OpenVLA checkpoint's camera frame (8-bit PNG): print the action it predicts")
                      ->excludes(ids)
                      ->excludes(text)
                      ->excludes(generate);
    cmd->add_option("--instruction", o.instruction, "With --image: the task, as OpenVLA's prompt takes it")->needs(image);
    for (CLI::Option* option : add_openvla_options(cmd, o.openvla, "With --image")) option->needs(image);
    cmd->add_flag("--json", o.json, "With --image: print one JSON object (action_tokens, bins, action, unnorm_key)")->needs(image);
    add_threads_option(cmd, o.threads, "Threads");
    cmd->callback([] { run(o); });
}

}  // namespace interp::cli
