// interp forward: run the model (src/model/engine.h) on ids or text, optionally steering a neuron
// set, and write the logits of every position (and the recorded activations) as safetensors.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>

#include "cli/commands.h"
#include "cli/table.h"
#include "core/error.h"
#include "core/json-file.h"
#include "core/safetensors.h"
#include "interp/match.h"
#include "model/engine.h"

namespace interp::cli {

namespace {

std::vector<int64_t> parse_ids(const std::string& spec) {
    std::vector<int64_t> ids;
    size_t start = 0;
    while (start < spec.size()) {
        size_t comma = spec.find(',', start);
        const std::string item = spec.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
        try {
            size_t used = 0;
            ids.push_back(std::stoll(item, &used));
            if (used != item.size()) throw std::invalid_argument("");
        } catch (const std::logic_error&) {
            fail("--ids: '", item, "' is not an integer (give comma-separated token ids, for example 1,306,4874)");
        }
        start = comma == std::string::npos ? spec.size() : comma + 1;
    }
    return ids;
}

}  // namespace

void add_forward_command(CLI::App& app) {
    auto* cmd = app.add_subcommand("forward", "Run the model on token ids or text, optionally steering a neuron set, "
                                              "and write every position's logits");
    struct Options {
        std::string model, ids, text, set, mode = "replace", out;
        float alpha = 0;
        bool record = false;
        int generate = 0, threads = 0;
    };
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
    cmd->callback([] {
        Checkpoint ck(o.model);
        std::vector<int64_t> tokens;
        if (!o.ids.empty()) {
            tokens = parse_ids(o.ids);
        } else if (!o.text.empty()) {
            tokens = ck.tokenizer().encode(o.text);
            tokens.insert(tokens.begin(), ck.tokenizer().bos_id());
        } else {
            fail("forward: give --ids or --text");
        }
        if (tokens.empty()) fail("forward: --ids is empty");
        Engine engine(ck, o.threads);
        EngineState state = engine.new_state();
        if (!o.set.empty()) {
            const NeuronSet set = neuron_set_read(o.set);
            neurons_check_fit(set.model, set.neurons, o.set, model_info(ck));
            state.hook.mode = o.mode == "add" ? HookMode::add : o.mode == "scale" ? HookMode::scale : HookMode::replace;
            for (const Neuron& n : set.neurons) {
                state.hook.layers.push_back(n.layer);
                state.hook.neurons.push_back(n.index);
                state.hook.alpha.push_back(o.alpha);
            }
            state.hook.record = o.record;
        } else if (o.record) {
            fail("forward: --record needs --set (the neurons to record)");
        }
        const std::vector<float> logits = engine.forward(state, tokens);
        const int64_t T = static_cast<int64_t>(tokens.size()), V = ck.lm_head().rows();

        if (!o.out.empty()) {
            SafetensorsWriter w;
            w.set_metadata("schema", "interp.forward/1");
            w.set_metadata("fingerprint", ck.fingerprint());
            w.set_metadata("ids", nlohmann::json(tokens).dump());
            w.set_metadata("hook", o.set.empty() ? "none" : cat(o.mode, " alpha=", o.alpha, " set=", o.set));
            w.add("logits", DType::F32, {T, V}, [&](uint8_t* dst) { std::memcpy(dst, logits.data(), logits.size() * 4); });
            if (o.record)
                w.add("recorded", DType::F32, {static_cast<int64_t>(state.recorded.size())},
                      [&](uint8_t* dst) { std::memcpy(dst, state.recorded.data(), state.recorded.size() * 4); });
            w.write(o.out);
        }

        // The most likely next tokens after the last position.
        const float* last = logits.data() + (T - 1) * V;
        std::vector<int64_t> order(V);
        for (int64_t i = 0; i < V; ++i) order[i] = i;
        const int64_t top = std::min<int64_t>(5, V);
        std::partial_sort(order.begin(), order.begin() + top, order.end(), [&](int64_t a, int64_t b) { return last[a] > last[b]; });
        double m = last[order[0]], sum = 0;
        for (int64_t i = 0; i < V; ++i) sum += std::exp(double(last[i]) - m);
        std::printf("%lld positions%s; next token after the last:\n", static_cast<long long>(T),
                    o.set.empty() ? "" : cat(", hook ", o.mode, " alpha ", o.alpha, " on ", state.hook.neurons.size(), " neurons").c_str());
        for (int64_t i = 0; i < top; ++i)
            std::printf("  %7lld  %s %.4f\n", static_cast<long long>(order[i]),
                        pad(visible_piece(ck.tokenizer().piece(order[i])), 16).c_str(), std::exp(double(last[order[i]]) - m) / sum);
        if (o.record) {
            std::printf("recorded activations:");
            for (float r : state.recorded) std::printf(" %.4g", r);
            std::printf("\n");
        }
        if (o.generate > 0) {
            std::vector<int64_t> generated;
            int64_t next = order[0];
            for (int i = 0; i < o.generate; ++i) {
                generated.push_back(next);
                const std::vector<float> step = engine.forward(state, {next}, false);
                next = std::max_element(step.begin(), step.end()) - step.begin();
            }
            std::printf("greedy continuation: %s\n", visible_piece(ck.tokenizer().decode(generated)).c_str());
        }
        if (!o.out.empty()) std::printf("wrote %s\n", o.out.c_str());
    });
}

}  // namespace interp::cli
