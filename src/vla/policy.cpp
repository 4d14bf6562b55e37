// The acting policy: a policy folder loaded once, then one control step per act() (policy.h).
#include "src/vla/policy.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <utility>

#include "src/core/error.h"
#include "src/core/json-file.h"
#include "src/core/safetensors.h"
#include "src/policy/ops.h"

namespace fs = std::filesystem;

namespace interp::vla {

namespace {

constexpr const char* kSchema = "interp.policy/1";

// A projector tensor as f32, read from whichever file of the checkpoint holds it, checked against
// the shape config.json implies.
std::vector<float> projector_tensor(const model::Checkpoint& ck, const std::vector<SafetensorsFile>& files, const std::string& name,
                                    const std::vector<int64_t>& shape) {
    for (const SafetensorsFile& file : files) {
        const TensorInfo* t = file.find(name);
        if (!t) continue;
        if (!dtype_is_float_weight(t->dtype))
            fail(file.path(), ": tensor '", name, "': dtype ", dtype_name(t->dtype), ", expected F32, F16 or BF16");
        if (t->shape != shape)
            fail(file.path(), ": tensor '", name, "': shape ", shape_string(t->shape), ", but config.json implies ",
                 shape_string(shape));
        std::vector<float> values(t->numel());
        convert_to_f32(t->dtype, file.data(*t), values.data(), values.size());
        return values;
    }
    const std::string where = ck.sharded() ? (fs::path(ck.dir()) / "model.safetensors.index.json").string()
                                           : ck.shards().front().path;
    fail(where, ": no tensor '", name, "': a policy folder holds its observation projector (projector.fc1/fc2) beside the "
                "LLaMA tensors");
}

const nlohmann::json& policy_entry(const nlohmann::json& policy, const char* key, const std::string& where) {
    const auto it = policy.find(key);
    if (it == policy.end())
        fail(where, ": interp_policy has no \"", key, "\" (a policy folder written by interp train-policy has one)");
    return *it;
}

// softmax(logits[ids]) in double.
std::vector<double> softmax_over(const float* logits, const std::vector<int64_t>& ids) {
    double top = -INFINITY, sum = 0;
    for (int64_t id : ids) top = std::max(top, double(logits[id]));
    std::vector<double> p(ids.size());
    for (size_t i = 0; i < ids.size(); ++i) sum += p[i] = std::exp(double(logits[ids[i]]) - top);
    for (double& v : p) v /= sum;
    return p;
}

}  // namespace

struct VlaModel::Impl {
    std::string dir, config_path;
    model::Checkpoint ck;
    model::Engine engine;
    Grammar grammar;
    ObservationLayout layout;
    PhraseTokens phrase;
    int64_t hidden = 0;
    std::vector<float> fc1_w, fc1_b, fc2_w, fc2_b;  // the projector, f32

    explicit Impl(const std::string& folder)
        : dir(folder), config_path((fs::path(folder) / "config.json").string()), ck(folder), engine(ck, 1) {
        const nlohmann::json& raw = ck.config().raw;
        const auto policy = raw.find("interp_policy");
        if (policy == raw.end() || !policy->is_object())
            fail(config_path, ": no \"interp_policy\" object: not a policy folder (interp train-policy writes one)");
        if (json_get_string(*policy, "schema", config_path + ": interp_policy") != kSchema)
            fail(config_path, ": interp_policy.schema '", (*policy)["schema"].get<std::string>(), "', expected '", kSchema, "'");
        const nlohmann::json& projector = policy_entry(*policy, "projector", config_path);
        layout = ObservationLayout::from_json(policy_entry(*policy, "observation", config_path),
                                              config_path + ": interp_policy.observation");
        grammar = Grammar::from_json(policy_entry(*policy, "grammar", config_path), config_path + ": interp_policy.grammar");
        if (!ck.tokenizer().available()) fail(dir, ": no tokenizer.model (the policy's words need it)");
        phrase = phrase_tokens(ck.tokenizer(), grammar, (fs::path(dir) / "tokenizer.model").string());
        load_projector(projector);
    }

    void load_projector(const nlohmann::json& projector) {
        const std::string where = config_path + ": interp_policy.projector";
        const int64_t prefix = json_get_int(projector, "prefix_vectors", where);
        const int64_t input = json_get_int(projector, "input_size", where);
        hidden = json_get_int(projector, "hidden_size", where);
        if (json_get_string(projector, "activation", where) != "gelu") fail(where, ": activation must be \"gelu\"");
        if (prefix != layout.slots)
            fail(where, ": prefix_vectors ", prefix, ", but the observation layout has ", layout.slots, " slots");
        if (input != layout.dim())
            fail(where, ": input_size ", input, ", but the observation layout's vectors have ", layout.dim(), " values");
        const int64_t d = ck.config().d_model;
        std::vector<SafetensorsFile> files;
        for (const model::ShardInfo& shard : ck.shards()) files.emplace_back(shard.path);
        auto load = [&](const char* name, std::vector<int64_t> shape) { return projector_tensor(ck, files, name, shape); };
        fc1_w = load("projector.fc1.weight", {hidden, input});
        fc1_b = load("projector.fc1.bias", {hidden});
        fc2_w = load("projector.fc2.weight", {d, hidden});
        fc2_b = load("projector.fc2.bias", {d});
    }
};

VlaModel::VlaModel(const std::string& dir) : impl_(std::make_unique<Impl>(dir)) {}
VlaModel::~VlaModel() = default;

const std::string& VlaModel::dir() const { return impl_->dir; }
const model::Checkpoint& VlaModel::checkpoint() const { return impl_->ck; }
const model::Engine& VlaModel::engine() const { return impl_->engine; }
const Grammar& VlaModel::grammar() const { return impl_->grammar; }
const ObservationLayout& VlaModel::layout() const { return impl_->layout; }
const PhraseTokens& VlaModel::phrase() const { return impl_->phrase; }

std::unique_ptr<PolicyRun> VlaModel::start(const std::string& instruction) const {
    return std::make_unique<VlaPolicy>(*this, instruction);
}

std::optional<std::pair<int, double>> VlaModel::word_axis(const std::string& word) const {
    const std::string bare = model::without_word_marker(word);
    for (const Slot& slot : grammar().slots) {
        const int axis = slot.name == "x" ? 0 : slot.name == "y" ? 1 : slot.name == "z" ? 2 : -1;
        if (axis < 0) continue;
        for (size_t w = 0; w < slot.words.size(); ++w)
            if (slot.words[w] == bare && slot.values[w] != 0) return std::make_pair(axis, slot.values[w] > 0 ? 1.0 : -1.0);
    }
    return std::nullopt;
}

void VlaModel::check_suite(const sim::Suite& suite) const {
    layout_check(impl_->layout, *suite.scene, impl_->config_path);
    const int64_t words = static_cast<int64_t>(impl_->grammar.slots.size());
    for (const sim::Task& task : suite.tasks) {
        const int64_t positions = step_length(impl_->layout.slots,
                                              static_cast<int64_t>(instruction_tokens(impl_->ck.tokenizer(), task.instruction).size()),
                                              words);
        if (positions > impl_->ck.config().max_positions)
            fail(impl_->config_path, ": task '", task.name, "' of suite ", suite.name, " needs ", positions,
                 " positions a step, more than max_position_embeddings = ", impl_->ck.config().max_positions);
    }
}

void VlaModel::project(const float* observation, float* out) const {
    const Impl& m = *impl_;
    const int64_t n = m.layout.slots, hidden = m.hidden, d = m.ck.config().d_model;
    std::vector<float> pre(n * hidden), activated(n * hidden);
    policy::linear_forward<float>(pre.data(), observation, m.fc1_w.data(), m.fc1_b.data(), n, m.layout.dim(), hidden);
    policy::gelu_forward<float>(activated.data(), pre.data(), n * hidden);
    policy::linear_forward<float>(out, activated.data(), m.fc2_w.data(), m.fc2_b.data(), n, hidden, d);
}

VlaPolicy::VlaPolicy(const VlaModel& model, const std::string& instruction)
    : model_(model), state_(model.engine().new_state()) {
    const model::Engine& engine = model.engine();
    const int64_t d = model.checkpoint().config().d_model, slots = model.layout().slots;
    std::vector<int64_t> tail = instruction_tokens(model.checkpoint().tokenizer(), instruction);
    tail.push_back(model.phrase().separator);
    rows_ = engine.embed({model.checkpoint().tokenizer().bos_id()});
    rows_.resize((1 + slots) * d);
    const std::vector<float> rest = engine.embed(tail);
    rows_.insert(rows_.end(), rest.begin(), rest.end());
    observation_.resize(slots * model.layout().dim());
}

sim::Action VlaPolicy::act(const sim::Observation& observation) {
    const model::Engine& engine = model_.engine();
    const int64_t d = model_.checkpoint().config().d_model;
    const std::vector<std::vector<int64_t>>& slot_words = model_.phrase().slot_words;
    encode_observation(model_.layout(), observation, previous_, observation_.data());
    model_.project(observation_.data(), rows_.data() + d);

    state_.position = 0;
    std::vector<float> logits = engine.forward_embeddings(state_, rows_, false);
    if (state_.hook.record) prompt_recorded_ = state_.recorded;
    probabilities_.resize(slot_words.size());
    words_.resize(slot_words.size());
    for (size_t s = 0; s < slot_words.size(); ++s) {
        probabilities_[s] = softmax_over(logits.data(), slot_words[s]);
        const size_t best = std::max_element(probabilities_[s].begin(), probabilities_[s].end()) - probabilities_[s].begin();
        words_[s] = slot_words[s][best];
        if (s + 1 < slot_words.size()) logits = engine.forward(state_, {words_[s]}, false);
    }
    previous_ = action_from_probabilities(model_.grammar(), probabilities_);
    return previous_;
}

std::vector<float> VlaPolicy::last_inputs() const {
    std::vector<float> inputs = rows_;
    for (size_t s = 0; s + 1 < words_.size(); ++s) {
        const std::vector<float> row = model_.engine().embed({words_[s]});
        inputs.insert(inputs.end(), row.begin(), row.end());
    }
    return inputs;
}

int64_t VlaPolicy::first_slot_position() const {
    return static_cast<int64_t>(rows_.size()) / model_.checkpoint().config().d_model - 1;
}

std::vector<std::string> VlaPolicy::said() const {
    std::vector<std::string> words;
    for (int64_t w : words_) words.push_back(model_.checkpoint().tokenizer().word(w));
    return words;
}

sim::Action VlaPolicy::act_unhooked(const sim::Observation& observation, sim::Env&) {
    return probe(observation, previous_, model::FfnHook{}).action;
}

StepOutcome VlaPolicy::probe(const sim::Observation& observation, const sim::Action& previous, const model::FfnHook& hook) {
    // act() changes the hook's recording and the memory of the last step; both are put back.
    model::FfnHook own = std::move(state_.hook);
    const sim::Action own_previous = previous_;
    std::vector<std::vector<double>> probabilities = probabilities_;
    std::vector<int64_t> words = words_;
    std::vector<float> prompt_recorded = prompt_recorded_, recorded = state_.recorded;
    state_.hook = hook;
    previous_ = previous;
    StepOutcome out;
    out.action = act(observation);
    out.inputs = last_inputs();
    out.probabilities = std::exchange(probabilities_, std::move(probabilities));
    out.words = std::exchange(words_, std::move(words));
    state_.hook = std::move(own);
    previous_ = own_previous;
    prompt_recorded_ = std::move(prompt_recorded);
    state_.recorded = std::move(recorded);
    return out;
}

}  // namespace interp::vla
