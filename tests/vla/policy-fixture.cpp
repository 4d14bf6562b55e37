#include "vla/policy-fixture.h"

#include <cstring>

#include "helpers.h"
#include "interp/match.h"
#include "interp/neuron-set.h"
#include "src/core/safetensors.h"
#include "src/model/checkpoint.h"
#include "src/model/tokenizer.h"
#include "src/model/vocab-train.h"
#include "src/policy/network-file.h"
#include "src/sim/env.h"
#include "src/sim/suite.h"
#include "src/vla/grammar.h"
#include "src/vla/observation.h"

namespace fs = std::filesystem;
using namespace interp;
using namespace interp::model;

namespace test {

namespace {

// Every instruction of the named suites, and a few phrases in the grammar's words.
std::vector<std::string> vocabulary_sentences(const std::vector<sim::Suite>& suites, const vla::Grammar& grammar) {
    std::vector<std::string> sentences;
    for (const sim::Suite& suite : suites)
        for (const sim::Task& task : suite.tasks) sentences.push_back(task.instruction);
    for (const vla::Slot& slot : grammar.slots)
        for (const std::string& word : slot.words) sentences.push_back(grammar.separator + " " + word + " hold fast open");
    return sentences;
}

// model.safetensors rewritten without the projector's tensors.
void drop_projector_tensors(const fs::path& dir) {
    const fs::path path = dir / "model.safetensors", temp = dir / "model.safetensors.tmp";
    {
        const SafetensorsFile file(path.string());
        SafetensorsWriter writer;
        for (const TensorInfo& t : file.tensors()) {
            if (t.name.rfind("projector.", 0) == 0) continue;
            const uint8_t* data = file.data(t);
            writer.add(t.name, t.dtype, t.shape, [data, n = t.nbytes()](uint8_t* dst) { std::memcpy(dst, data, n); });
        }
        writer.write(temp.string());
    }
    fs::rename(temp, path);
}

}  // namespace

policy::Network<float> tiny_policy_write(const fs::path& dir, const TinyPolicyOptions& options) {
    std::vector<sim::Suite> suites;
    std::vector<const sim::Scene*> scenes;
    for (const std::string& name : options.suites) suites.push_back(sim::Suite::named(name));
    for (const sim::Suite& suite : suites) scenes.push_back(suite.scene.get());
    const vla::ObservationLayout layout = vla::layout_for(scenes);
    const vla::Grammar grammar = vla::Grammar::standard(0.012, 0.004);

    VocabParams vocab;
    vocab.vocab_size = 360;
    for (const std::string& word : grammar.words()) vocab.user_symbols.push_back("\xe2\x96\x81" + word);
    fs::create_directories(dir);
    const fs::path tokenizer = dir.parent_path() / (dir.filename().string() + ".tokenizer.model");
    vocab_train_file(tokenizer.string(), vocabulary_sentences(suites, grammar), vocab);

    policy::NetworkConfig c;
    c.vocab = Tokenizer::load(tokenizer.string()).size();
    c.d_model = 32;
    c.n_layers = 2;
    c.n_heads = 4;
    c.n_kv_heads = 2;
    c.d_ff = 64;
    c.max_positions = 96;
    c.n_prefix = layout.slots;
    c.obs_dim = layout.dim();
    c.projector_hidden = 24;
    policy::Network<float> network(c);
    network.init(options.seed);
    // init()'s 0.02 leaves every logit near 0 and every slot's words near a tie; weights 8 times
    // larger spread the logits over units, so that a word choice is never decided by rounding.
    for (const auto& t : network.tensors())
        if (t.name.find("norm") == std::string::npos)
            for (int64_t i = 0; i < t.numel; ++i) network.parameters()[t.offset + i] *= 8.0f;

    nlohmann::ordered_json grammar_json = grammar.to_json();
    if (!options.grammar_word.empty()) grammar_json["slots"][0]["words"][0] = options.grammar_word;
    policy::SaveOptions save;
    save.tokenizer = tokenizer.string();
    save.replace = true;
    if (options.observation) save.policy["observation"] = layout.to_json();
    if (options.grammar) save.policy["grammar"] = grammar_json;
    save.policy["suites"] = options.suites;
    policy::network_save(network, dir.string(), save);
    fs::remove(tokenizer);
    if (!options.projector_tensors) drop_projector_tensors(dir);
    return network;
}

interp::vla::TrainParams tiny_train_params(int threads) {
    vla::TrainParams p;
    p.network = vla::minivla_shape();
    p.network.d_model = 32;
    p.network.n_layers = 2;
    p.network.n_heads = 2;
    p.network.n_kv_heads = 2;
    p.network.d_ff = 64;
    p.network.projector_hidden = 32;
    p.demos.suites = {"goal"};
    p.demos.episodes_per_task = 1;
    p.demos.threads = threads;
    p.vocab_size = 400;
    p.steps = 40;
    p.lr = 1e-2;
    p.batch = 8;
    p.warmup = 5;
    p.threads = threads;
    return p;
}

const std::string& tiny_policy() {
    static TempDir dir;
    static const std::string path = [] {
        tiny_policy_write(dir / "policy");
        return (dir / "policy").string();
    }();
    return path;
}

void write_neuron_set(const std::string& path, const std::string& model_dir,
                      const std::vector<std::pair<int64_t, int64_t>>& neurons, const std::string& fingerprint) {
    const interp::model::Checkpoint ck(model_dir);
    interp::NeuronSet set;
    set.model = interp::model_info(ck);
    if (!fingerprint.empty()) set.model.fingerprint = fingerprint;
    for (const auto& [layer, index] : neurons) {
        interp::Neuron n;
        n.layer = layer;
        n.index = index;
        n.flat = layer * ck.config().d_ff + index;
        set.neurons.push_back(n);
    }
    interp::neuron_set_write(path, set);
}

}  // namespace test
