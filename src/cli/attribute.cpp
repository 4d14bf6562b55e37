// interp attribute: each FFN neuron's direct contribution to one token's logit at one position of
// a text, to a phrase word of one step of the embedded policy acting in a suite, or to one of the
// 7 action tokens an OpenVLA checkpoint decodes for a frame (a PNG, or an episode's step rendered
// as the policy sees it) (interp/attribution.h), ranked, with the measured effect of zeroing the strongest beside the
// linear estimate; printed as tables and written as interp.attribution/1. Parsing, the episode up
// to the step, and printing.
#include <cmath>
#include <cstdio>

#include "interp/attribution.h"
#include "interp/neuron-hook.h"
#include "interp/neuron-set.h"
#include "src/cli/args.h"
#include "src/cli/commands.h"
#include "src/cli/openvla-options.h"
#include "src/cli/table.h"
#include "src/core/error.h"
#include "src/core/json-file.h"
#include "src/core/provenance.h"
#include "src/model/ffn-hook.h"
#include "src/sim/camera.h"
#include "src/vision/openvla-vision.h"
#include "src/sim/rollout.h"
#include "src/vla/openvla.h"
#include "src/vla/policy.h"

namespace interp::cli {

namespace {

struct Options {
    std::string model, text, token, set, mode = "replace", out;
    std::string policy, suite = "goal", suite_file, task, slot;
    std::string image, instruction, dimension;  // an OpenVLA checkpoint's frame
    vla::OpenVlaOptions openvla;
    uint64_t seed = 0;
    int step = -1;
    int64_t position = -1, token_id = -1;
    float alpha = 0;
    AttributionParams params;
    int threads = 0;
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

// What is attributed: the engine and its inputs, the position and token, and words for the header.
struct Target {
    std::vector<float> inputs;
    int64_t position = 0, token = -1;
    std::string what;  // "text", "goal/open_drawer seed 3 step 40, slot z"
    nlohmann::ordered_json record;  // the file's description of it
};

model::FfnHook hook_of(const Options& o, const model::Checkpoint& ck) {
    if (o.set.empty()) return {};
    const auto mode = model::hook_mode_from_name(o.mode);
    if (!mode) usage_fail("--mode", "'", o.mode, "' is not replace, add or scale");
    return model::ffn_hook_make(neuron_set_ids(neuron_set_read(o.set), o.set, ck), *mode, o.alpha);
}

int64_t token_of(const Options& o, const model::Checkpoint& ck, const std::string& where) {
    if (o.token.empty()) return o.token_id;
    const auto id = ck.tokenizer().find_word(o.token);
    if (!id) fail("--token: '", o.token, "' is not one piece of ", where, "'s vocabulary (give --token-id N)");
    return *id;
}

Target text_target(const Options& o, const model::Engine& engine) {
    const model::Checkpoint& ck = engine.checkpoint();
    if (!ck.tokenizer().available()) fail(o.model, ": has no tokenizer.model: attribute needs it to read --text");
    std::vector<int64_t> ids = ck.tokenizer().encode(o.text);
    ids.insert(ids.begin(), ck.tokenizer().bos_id());
    Target t;
    t.inputs = engine.embed(ids);
    t.position = o.position < 0 ? static_cast<int64_t>(ids.size()) - 1 : o.position;
    if (t.position >= static_cast<int64_t>(ids.size()))
        fail("--position: ", t.position, " is past the text's ", ids.size(), " tokens (0-", ids.size() - 1, ", 0 the BOS)");
    t.token = token_of(o, ck, o.model);
    t.what = cat("position ", t.position, " (", visible_piece(ck.tokenizer().piece(ids[t.position])), ") of the text");
    t.record = {{"text", o.text}, {"ids", ids}};
    return t;
}

// The task --task names in `suite` (checked against the model first).
int step_task(const Options& o, const sim::Suite& suite, const vla::PolicyModel& model) {
    model.check_suite(suite);
    if (o.task.empty()) usage_fail("--task", "name the task whose step is attributed");
    return suite.task_index(o.task);
}

// Runs the episode of --seed with `act` up to control step --step, leaving `env` at that step's
// state; one error line when the episode ends before it.
void run_to_step(const Options& o, const sim::Suite& suite, int task, sim::Env& env, const sim::Policy& act) {
    sim::EpisodeResult result;
    if (!sim::run_episode_until(suite, suite.tasks[task], env, o.seed, act, o.step, &result))
        fail("--step: ", o.step, " is past the episode's end: ", suite.name, "/", suite.tasks[task].name, " seed ", o.seed, " ",
             result.success ? "succeeds" : "stops", " after ", result.steps(), " steps (0-", result.steps() - 1, ")");
}

// The policy acts from the seed's layout up to control step `o.step` (the warm-up's counted, as
// `sim` counts them), with the set's hook if one is given; that step's inputs are attributed.
Target step_target(const Options& o, const vla::VlaModel& model, const model::FfnHook& hook) {
    const sim::Suite suite = sim::Suite::chosen(o.suite, o.suite_file);
    const int task = step_task(o, suite, model);
    sim::Env env(*suite.scene);
    vla::VlaPolicy policy(model, suite.tasks[task].instruction);
    policy.hook() = hook;
    run_to_step(o, suite, task, env, [&](const sim::Observation& observation) { return policy.act(observation); });
    const vla::Grammar& grammar = model.grammar();
    size_t slot = 0;
    if (!o.slot.empty()) {
        while (slot < grammar.slots.size() && grammar.slots[slot].name != o.slot) ++slot;
        if (slot == grammar.slots.size()) {
            std::string names;
            for (const auto& g : grammar.slots) names += (names.empty() ? "" : ", ") + g.name;
            fail("--slot: '", o.slot, "' is not a slot of the policy's phrase (", names, ")");
        }
    }
    Target t;
    t.inputs = policy.last_inputs();
    t.position = policy.first_slot_position() + static_cast<int64_t>(slot);
    t.token = o.token.empty() && o.token_id < 0 ? policy.words()[slot] : token_of(o, model.checkpoint(), o.policy);
    std::string phrase;
    for (int64_t w : policy.words()) phrase += (phrase.empty() ? "" : " ") + model.checkpoint().tokenizer().word(w);
    t.what = cat(suite.name, "/", suite.tasks[task].name, " seed ", o.seed, " step ", o.step, ", slot ", grammar.slots[slot].name,
                 " (the phrase said: ", phrase, ")");
    t.record = {{"suite", suite.name}, {"task", suite.tasks[task].name}, {"seed", o.seed}, {"step", o.step},
                {"slot", grammar.slots[slot].name}, {"phrase", phrase}, {"instruction", suite.tasks[task].instruction}};
    return t;
}

// The action dimension --dimension names (x, y, z, roll, pitch, yaw, gripper, or 0-6); 0 when not given.
int dimension_of(const Options& o) {
    if (o.dimension.empty()) return 0;
    for (int k = 0; k < vla::kActionDims; ++k)
        if (o.dimension == vla::OpenVlaModel::dimension_name(k) || o.dimension == cat(k)) return k;
    usage_fail("--dimension", "'", o.dimension, "' is not an action dimension (x, y, z, roll, pitch, yaw, gripper, or 0-6)");
}

// The frame an OpenVLA checkpoint acts on: --image, or the episode's env at --step rendered as the
// policy renders it (the run acting with the hook up to that step).
RgbImage openvla_frame(const Options& o, const vla::OpenVlaModel& model, const model::FfnHook& hook, std::string& instruction,
                       nlohmann::ordered_json& record) {
    if (!o.image.empty()) {
        if (o.instruction.empty()) usage_fail("--image", "needs --instruction (what the robot is asked to do)");
        instruction = o.instruction;
        record = {{"image", o.image}, {"instruction", instruction}};
        return png_read_rgb(o.image);
    }
    if (o.step < vla::kLiberoWaitSteps)
        usage_fail("--step", o.step, " is one of LIBERO's ", vla::kLiberoWaitSteps, " wait steps, where the model does not act: give ",
                   vla::kLiberoWaitSteps, " or later");
    const sim::Suite suite = sim::Suite::chosen(o.suite, o.suite_file);
    const int task = step_task(o, suite, model);
    instruction = suite.tasks[task].instruction;
    sim::Env env(*suite.scene);
    const std::unique_ptr<vla::PolicyRun> run = model.start(instruction);
    run->hook() = hook;
    run_to_step(o, suite, task, env, [&](const sim::Observation& observation) { return run->act(observation, env); });
    record = {{"suite", suite.name}, {"task", suite.tasks[task].name}, {"seed", o.seed}, {"step", o.step}, {"instruction", instruction}};
    sim::Camera camera(*suite.scene, vla::kOpenVlaFrame, vla::kOpenVlaFrame);
    return camera.render(env, "front");
}

// One action token of an OpenVLA frame: the model decodes the 7 (with the hook); the logit of
// dimension k's token is attributed at the position it was chosen from, after the prompt's rows
// and the k tokens decoded before it, as decoding fed them.
Target openvla_target(const Options& o, const vla::OpenVlaModel& model, const model::FfnHook& hook) {
    const int dim = dimension_of(o);
    std::string instruction;
    Target t;
    const RgbImage frame = openvla_frame(o, model, hook, instruction, t.record);
    model::EngineState state = model.engine().new_state();
    state.hook = hook;
    t.inputs = model.prompt_inputs(frame, instruction);
    const vla::OpenVlaStep step = model.decode(state, t.inputs, o.openvla.unnorm_key);
    const std::vector<float> decoded = model.engine().embed({step.tokens.begin(), step.tokens.begin() + dim});
    t.inputs.insert(t.inputs.end(), decoded.begin(), decoded.end());
    t.position = step.prompt_positions + dim - 1;
    t.token = o.token.empty() && o.token_id < 0 ? step.tokens[dim] : token_of(o, model.checkpoint(), model.dir());
    t.what = cat(t.record.contains("suite") ? cat(t.record["suite"].get<std::string>(), "/", t.record["task"].get<std::string>(), " seed ",
                                                   o.seed, " step ", o.step)
                                              : o.image,
                 ", action ", vla::OpenVlaModel::dimension_name(dim), " (token ", dim + 1, " of ", vla::kActionDims, ", bin ",
                 step.bins[dim], ", ", fixed(step.action[dim], 4), " un-normalised with '", step.unnorm_key, "')");
    t.record["dimension"] = vla::OpenVlaModel::dimension_name(dim);
    t.record["action_tokens"] = step.tokens;
    t.record["bins"] = step.bins;
    t.record["action"] = step.action;
    t.record["unnorm_key"] = step.unnorm_key;
    return t;
}

void print_and_write(const Options& o, const model::Checkpoint& ck, const Target& t, const Attribution& a) {
    std::printf("%s: the logit of %s (token %lld) is %.4f; final-norm scale s = %.5f\n", t.what.c_str(),
                visible_piece(ck.tokenizer().piece(a.token)).c_str(), static_cast<long long>(a.token), a.logit, a.norm_scale);
    std::printf("FFN neurons' direct contributions sum to %+.4f; the rest of the logit, %+.4f, is the embedding's and attention's\n",
                a.ffn_total, a.logit - a.ffn_total);
    std::vector<std::vector<std::string>> layers = {{"layer", "sum of its neurons"}};
    for (size_t l = 0; l < a.layer_sums.size(); ++l) layers.push_back({cat(l), fixed(a.layer_sums[l], 4)});
    std::printf("\nper layer\n");
    print_aligned(layers, 2);
    print_list("promoting the token (contribution = activation × logit/unit, the norm's scale held at s)", a.promoters, ck);
    print_list("suppressing it", a.suppressors, ck);
    if (a.ablated > 0)
        std::printf("\nzeroing %lld neurons (every position, one forward pass each): the change has the estimate's sign for %.0f%%; "
                    "Spearman's rank correlation with the estimate %s\n",
                    static_cast<long long>(a.ablated), 100 * a.sign_agreement,
                    std::isnan(a.rank_correlation) ? "n/a (fewer than 2 neurons, or a constant ranking)" : fixed(a.rank_correlation, 3).c_str());
    if (o.out.empty()) return;
    nlohmann::ordered_json layer_sums = a.layer_sums;
    json_write_file(o.out, {{"schema", "interp.attribution/1"},
                            {"provenance", provenance_json(this_run())},
                            {"model", {{"dir", ck.dir()}, {"fingerprint", ck.fingerprint()}}},
                            {"input", t.record},
                            {"position", a.position},
                            {"token", a.token},
                            {"piece", ck.tokenizer().piece(a.token)},
                            {"logit", a.logit},
                            {"norm_scale", a.norm_scale},
                            {"linearisation", "contribution = m(P) * s * (W_U[t] * g) . v, s = 1/sqrt(mean(x_P^2) + eps) held at "
                                              "the value the model computed"},
                            {"hook", o.set.empty() ? "none" : cat(o.mode, " alpha=", o.alpha, " set=", o.set)},
                            {"parameters", {{"top", o.params.top}, {"ablate", o.params.ablate}}},
                            {"ffn_total", a.ffn_total},
                            {"layer_sums", layer_sums},
                            {"promoters", list_json(a.promoters)},
                            {"suppressors", list_json(a.suppressors)},
                            {"ablation", {{"neurons", a.ablated}, {"sign_agreement", a.sign_agreement}, {"rank_correlation", a.rank_correlation}}}});
    std::printf("\nwrote %s\n", o.out.c_str());
}

void run(const Options& o) {
    const bool text = !o.model.empty();
    if (text == !o.policy.empty()) usage_fail("--policy", "give a MODEL_DIR with --text, or --policy DIR with --task and --step");
    if (!o.image.empty() && !text) usage_fail("--image", "a frame goes with an OpenVLA MODEL_DIR; a --policy acts from a --step");
    if (text && o.text.empty() && o.image.empty())
        usage_fail("--text", "give the text whose position is attributed (or, for an OpenVLA checkpoint, an --image)");
    if (!o.text.empty() && !o.image.empty()) usage_fail("--text", "attributes a text or an OpenVLA frame (--image), not both");
    if (!text && o.step < 0) usage_fail("--step", "give the control step attributed (0 is the first, the warm-up's counted)");
    if (!text && o.position >= 0) usage_fail("--position", "a policy step's position is its slot's: give --slot");
    if (text && !o.slot.empty()) usage_fail("--slot", "names a slot of a policy's phrase: give --policy");
    const bool frame = !o.image.empty() || (!text && vision::has_vision(model::Checkpoint(o.policy)));
    if (!frame && (!o.dimension.empty() || openvla_options_given(o.openvla) || !o.instruction.empty()))
        usage_fail("--dimension", "--dimension, --instruction, --unnorm-key, --center-crop and --activations are for an OpenVLA "
                                  "checkpoint's frame");
    if (frame) {
        if (o.position >= 0) usage_fail("--position", "an action token's position is its dimension's: give --dimension");
        if (!o.slot.empty()) usage_fail("--slot", "names a slot of the embedded policy's phrase: give --dimension");
        const vla::OpenVlaModel model(text ? o.model : o.policy, o.threads, o.openvla);
        const model::FfnHook hook = hook_of(o, model.checkpoint());
        const Target t = openvla_target(o, model, hook);
        print_and_write(o, model.checkpoint(), t, attribute_inputs(model.engine(), t.inputs, t.position, t.token, hook, o.params));
        return;
    }
    if (text) {
        const model::Checkpoint ck(o.model);
        const model::Engine engine(ck, o.threads);
        const Target t = text_target(o, engine);
        print_and_write(o, ck, t, attribute_inputs(engine, t.inputs, t.position, t.token, hook_of(o, ck), o.params));
        return;
    }
    const std::unique_ptr<vla::PolicyModel> opened = vla::policy_open(o.policy, {}, o.threads);
    const auto* model = dynamic_cast<const vla::VlaModel*>(opened.get());  // OpenVLA went the frame's way above
    const model::FfnHook hook = hook_of(o, model->checkpoint());
    const Target t = step_target(o, *model, hook);
    print_and_write(o, model->checkpoint(), t, attribute_inputs(model->engine(), t.inputs, t.position, t.token, hook, o.params));
}

}  // namespace

void add_attribute_command(CLI::App& app) {
    auto* cmd = app.add_subcommand("attribute", "Each FFN neuron's direct contribution to a token's logit at one position of a "
                                                "text, or to a word the policy said at one step, ranked, with the measured "
                                                "effect of zeroing the strongest");
    static Options o;
    cmd->add_option("MODEL_DIR", o.model, "Checkpoint folder, for a --text (or an OpenVLA checkpoint, for an --image)");
    cmd->add_option("--text", o.text, "The text (a BOS is put before it)");
    cmd->add_option("--position", o.position, "The position attributed, 0 being the BOS (default: the last)");
    cmd->add_option("--image", o.image, "An OpenVLA checkpoint's camera frame (8-bit PNG): attribute an action token of it");
    cmd->add_option("--instruction", o.instruction, "With --image: the task, as OpenVLA's prompt takes it");
    cmd->add_option("--dimension", o.dimension, "An OpenVLA action's dimension whose token is attributed: x, y, z, roll, "
                                                "pitch, yaw, gripper, or 0-6 (default: x)");
    add_openvla_options(cmd, o.openvla, "OpenVLA");
    cmd->add_option("--policy", o.policy, "A policy folder (models/minivla) or an OpenVLA checkpoint, for a step of an episode");
    auto* suite = cmd->add_option("--suite", o.suite, "The step's suite")->capture_default_str();
    cmd->add_option("--suite-file", o.suite_file, "A suite file of your own (interp.suite/1, see src/sim/suite.h)")->excludes(suite);
    cmd->add_option("--task", o.task, "The step's task, by name or 0-based index");
    cmd->add_option("--seed", o.seed, "The episode's seed")->capture_default_str();
    cmd->add_option("--step", o.step, "The control step, 0 the first (the warm-up's counted, as interp sim counts)");
    cmd->add_option("--slot", o.slot, "The phrase slot whose word is attributed (default: the first, z)");
    auto* word = cmd->add_option("--token", o.token, "The token whose logit is attributed, as a word (default: the one ranked "
                                                     "first, or the word the policy said)");
    cmd->add_option("--token-id", o.token_id, "The same, as a token id")->excludes(word);
    cmd->add_option("--set", o.set, "Run with this neuron set's activations hooked (interp.neuron_set/1)");
    cmd->add_option("--mode", o.mode, "The hook's mode: replace (add and scale cannot also zero a neuron)")->capture_default_str();
    cmd->add_option("--alpha", o.alpha, "The hook's value")->capture_default_str();
    cmd->add_option("--top", o.params.top, "Neurons listed at each end")->capture_default_str()->check(positive());
    cmd->add_option("--ablate", o.params.ablate, "Of those, the strongest zeroed and measured (one forward pass each)")
        ->capture_default_str()
        ->check(non_negative());
    add_threads_option(cmd, o.threads, "Threads of the forward passes");
    cmd->add_option("-o,--out", o.out, "Write the attribution here (interp.attribution/1 JSON)")->check(output_path(Output::file));
    cmd->footer("\nExamples:\n"
                "  interp attribute --policy models/minivla --suite goal --task open_drawer --seed 0 --step 40 --slot z\n"
                "  interp attribute models/minivla --text \"move the arm up\" --token up\n"
                "  interp attribute /data/openvla-7b --image frame.png --instruction \"open the drawer\" --dimension z\n"
                "  interp attribute --policy /data/openvla-7b --suite goal --task open_drawer --step 40 --dimension z\n"
                "  interp attribute MODEL --text \"the robot lifts the cup\" --position 4 --set set.json --alpha 5 --out a.json\n"
                "\nA neuron's contribution is its activation times its value vector's logit for the token, through the final\n"
                "RMSNorm with its scale held at the value the model computed at that position (the norm linearised there):\n"
                "the FFN neurons' contributions and the rest (embedding, attention) then sum to the logit exactly. Zeroing a\n"
                "neuron measures its whole effect, the indirect part through later layers and the norm included.\n");
    cmd->callback([] { run(o); });
}

}  // namespace interp::cli
