// Behaviour cloning of the embedded VLA (see train.h).
#include "src/vla/train.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <numeric>
#include <random>

#include <unistd.h>

#include "src/core/error.h"
#include "src/model/tokenizer.h"
#include "src/model/vocab-train.h"
#include "src/policy/network-file.h"
#include "src/sim/expert.h"
#include "src/sim/suite.h"
#include "src/vla/prompt.h"

namespace fs = std::filesystem;

namespace interp::vla {

namespace {

// A little plain English for the vocabulary beside the instructions and phrases, so that the
// tokenizer has ordinary words and pieces too (written for this project).
constexpr const char* kEnglish[] = {
    "The robot arm stands beside a wooden table in a small kitchen.",
    "A camera above the table watches the cubes, the bowl and the plate.",
    "When the gripper closes on a cube, the fingers press from both sides.",
    "Move the hand slowly near an object and quickly through free space.",
    "The drawer slides out when the handle is pulled and back when it is pushed.",
    "She asked the robot to carry the cup to the left side of the table.",
    "Lift the box a little higher so that it clears the edge of the basket.",
    "Lower the arm until the cube touches the plate, then open the hand.",
    "The shelf is low, so the arm must stay under it while it moves forward.",
    "After the task is done the arm waits above the table for the next command.",
    "Turn to the right, go backward two steps, and stop in front of the door.",
    "Each morning the kitchen is tidy: bowls on the shelf, cans in the cupboard.",
    "A good controller keeps the motion smooth and the speed steady.",
    "Heavy objects need a firm grasp; light ones slip if the grip is too weak.",
    "The yellow cube sits between the green cube and the milk carton.",
    "Put the butter back in the fridge and close the door behind you.",
    "Up and down, left and right, forward and backward: six directions of motion.",
    "The soup can rolls if it is placed on its side, so stand it upright.",
    "Measure the height of the hand above the table in centimetres.",
    "The basket is wide and deep, and every object fits inside it.",
};

// Sentences about motion for co-training the language head (as RT-2 co-trains on web text beside
// robot data): the motion words in ordinary English, so that their rows mean the words in any
// context, not only in the action phrase. Built from templates, the same every time.
std::vector<std::string> motion_sentences() {
    const char* directions[] = {"up", "down", "left", "right", "forward", "backward"};
    const char* opposite[] = {"down", "up", "right", "left", "backward", "forward"};
    const char* things[] = {"the arm", "the gripper", "the hand", "the robot"};
    const char* manners[] = {"slowly", "quickly", "a little", "all the way"};
    std::vector<std::string> out;
    for (int d = 0; d < 6; ++d) {
        for (const char* thing : things) {
            out.push_back(cat("move ", thing, " ", directions[d]));
            out.push_back(cat(thing, " moves ", directions[d], " and stops"));
        }
        for (const char* manner : manners) out.push_back(cat("go ", directions[d], " ", manner));
        out.push_back(cat(directions[d], " is the opposite of ", opposite[d]));
        out.push_back(cat("first move ", directions[d], ", then move ", opposite[d], " again"));
        for (int e = 0; e < 6; ++e)
            if (e / 2 != d / 2) out.push_back(cat("move ", directions[d], " and ", directions[e], " at the same time"));
    }
    return out;
}

struct TaskTokens {
    std::vector<int64_t> instruction;
};

std::vector<std::string> vocabulary_sentences(const Demos& demos, const Grammar& grammar,
                                              const std::vector<std::string>& text) {
    std::vector<std::string> sentences;
    for (const DemoTask& t : demos.tasks) sentences.push_back(t.instruction);
    // Every phrase the grammar can say, after its separator.
    std::vector<std::string> phrases = {grammar.separator};
    for (const Slot& s : grammar.slots) {
        std::vector<std::string> longer;
        for (const std::string& p : phrases)
            for (const std::string& w : s.words) longer.push_back(p + " " + w);
        phrases = std::move(longer);
    }
    sentences.insert(sentences.end(), phrases.begin(), phrases.end());
    for (const char* e : kEnglish) sentences.emplace_back(e);
    sentences.insert(sentences.end(), text.begin(), text.end());
    return sentences;
}

// Builds the batch of the given samples: the prompt layout of vla/prompt.h, the instruction's
// tokens and the separator as language-modelling targets, each slot's label as soft targets
// over its words, the most probable label word fed at the next position. Sample indices past
// the demonstrations are co-training sentences: BOS, the prefix slots holding the empty (all
// zero) observation, the sentence, every piece a language-modelling target.
class BatchBuilder {
public:
    BatchBuilder(const Demos& demos, const ObservationLayout& layout, const std::vector<TaskTokens>& tasks,
                 const PhraseTokens& phrase, const std::vector<std::vector<int64_t>>& texts, int64_t bos, int64_t pad,
                 double lm_weight, double text_weight)
        : demos_(demos), layout_(layout), tasks_(tasks), phrase_(phrase), texts_(texts), bos_(bos), pad_(pad),
          lm_weight_(lm_weight), text_weight_(text_weight) {
        for (const auto& w : phrase_.slot_words) width_ += static_cast<int64_t>(w.size());
    }

    int64_t longest() const {
        int64_t n = 0;
        for (int64_t i = 0; i < static_cast<int64_t>(tasks_.size()); ++i)
            n = std::max(n, step_length(layout_.slots, static_cast<int64_t>(tasks_[i].instruction.size()),
                                        static_cast<int64_t>(phrase_.slot_words.size())));
        for (const auto& t : texts_) n = std::max(n, 1 + layout_.slots + static_cast<int64_t>(t.size()));
        return n;
    }

    void build(const std::vector<int64_t>& samples, policy::Batch& b) const {
        const int64_t P = layout_.slots, S = static_cast<int64_t>(phrase_.slot_words.size());
        const int64_t per_obs = P * layout_.dim(), demos = demos_.size();
        auto text_of = [&](int64_t i) -> const std::vector<int64_t>& { return texts_[static_cast<size_t>(i - demos)]; };
        int64_t T = 0;
        for (int64_t i : samples)
            T = std::max(T, i >= demos ? 1 + P + static_cast<int64_t>(text_of(i).size())
                                       : step_length(P, static_cast<int64_t>(tasks_[demos_.task[i]].instruction.size()), S));
        const int64_t B = static_cast<int64_t>(samples.size()), rows = B * T;
        b.size = B;
        b.length = T;
        b.tokens.assign(rows, pad_);
        b.targets.assign(rows, -1);
        b.weights.assign(rows, 0.0f);
        b.observations.assign(B * per_obs, 0.0f);
        b.soft_begin.assign(rows + 1, 0);
        b.soft_tokens.clear();
        b.soft_mass.clear();
        for (int64_t k = 0; k < B; ++k) {
            const int64_t i = samples[k], base = k * T;
            b.tokens[base] = bos_;
            for (int64_t t = 1; t <= P; ++t) b.tokens[base + t] = -1;
            if (i >= demos) {
                const std::vector<int64_t>& text = text_of(i);
                for (size_t j = 0; j < text.size(); ++j) {
                    b.tokens[base + P + 1 + j] = text[j];
                    b.targets[base + P + j] = text[j];
                    b.weights[base + P + j] = static_cast<float>(text_weight_);
                }
                continue;
            }
            const std::vector<int64_t>& instr = tasks_[demos_.task[i]].instruction;
            const int64_t n = static_cast<int64_t>(instr.size());
            std::copy_n(demos_.observations.begin() + i * per_obs, per_obs, b.observations.begin() + k * per_obs);
            for (int64_t j = 0; j < n; ++j) b.tokens[base + P + 1 + j] = instr[j];
            b.tokens[base + P + 1 + n] = phrase_.separator;
            // Language modelling: the last prefix slot predicts the first instruction piece, and
            // so on up to the separator.
            for (int64_t j = 0; j <= n; ++j) {
                b.targets[base + P + j] = j < n ? instr[j] : phrase_.separator;
                b.weights[base + P + j] = static_cast<float>(lm_weight_);
            }
            const float* label = demos_.labels.data() + i * width_;
            for (int64_t s = 0; s < S; ++s) {
                const int64_t row = base + P + 1 + n + s, words = static_cast<int64_t>(phrase_.slot_words[s].size());
                b.weights[row] = 1.0f;
                // The slot's soft targets: every one of its words (its choices), counted at the
                // row; the rows come in increasing order, so the compressed rows are their sums.
                for (int64_t w = 0; w < words; ++w) {
                    b.soft_tokens.push_back(phrase_.slot_words[s][w]);
                    b.soft_mass.push_back(label[w]);
                }
                b.soft_begin[row + 1] = words;
                if (s + 1 < S) {
                    const SlotLabel slot(label, label + words);
                    b.tokens[row + 1] = phrase_.slot_words[s][label_word(slot)];
                }
                label += words;
            }
        }
        for (int64_t r = 0; r < rows; ++r) b.soft_begin[r + 1] += b.soft_begin[r];
    }

private:
    const Demos& demos_;
    const ObservationLayout& layout_;
    const std::vector<TaskTokens>& tasks_;
    const PhraseTokens& phrase_;
    const std::vector<std::vector<int64_t>>& texts_;
    int64_t bos_, pad_, width_ = 0;
    double lm_weight_, text_weight_;
};

double learning_rate(const TrainParams& p, int64_t step) {
    if (step < p.warmup) return p.lr * static_cast<double>(step + 1) / static_cast<double>(p.warmup);
    const double progress = static_cast<double>(step - p.warmup) / static_cast<double>(std::max<int64_t>(1, p.steps - p.warmup));
    const double cosine = 0.5 * (1 + std::cos(M_PI * std::min(1.0, progress)));
    return p.lr * (p.lr_floor + (1 - p.lr_floor) * cosine);
}

std::vector<const sim::Scene*> scenes_of(const std::vector<sim::Suite>& suites) {
    std::vector<const sim::Scene*> scenes;
    for (const sim::Suite& s : suites) scenes.push_back(s.scene.get());
    return scenes;
}

// Optimiser steps over shuffled passes through the demonstrations (indices [0, demos)), each
// batch also holding its share of the `sentences` co-training sentences (indices after them);
// reports every 25 steps. Returns the loss of every step.
std::vector<double> behaviour_cloning(const TrainParams& p, const BatchBuilder& builder, int64_t demos, int64_t sentences,
                                      policy::Network<float>& network, TrainProgress& progress,
                                      const std::function<void()>& report) {
    policy::AdamW optimizer(p.adamw, network.tensors());
    progress.total = p.steps;
    std::mt19937_64 rng(p.seed ^ 0x5eedb47c4ull);
    std::vector<int64_t> order(static_cast<size_t>(demos));
    std::iota(order.begin(), order.end(), 0);
    size_t cursor = order.size();
    policy::Batch batch;
    std::vector<int64_t> picked;
    std::vector<double> losses;
    const int64_t per_batch = sentences == 0 ? 0 : static_cast<int64_t>(std::llround(p.text_fraction * p.batch));
    auto window_start = std::chrono::steady_clock::now();
    double window_loss = 0, window_norm = 0;
    int64_t window = 0;
    for (int64_t step = 0; step < p.steps; ++step) {
        picked.clear();
        for (int64_t k = 0; k < per_batch; ++k) picked.push_back(demos + static_cast<int64_t>(rng() % static_cast<uint64_t>(sentences)));
        while (static_cast<int64_t>(picked.size()) < p.batch) {
            if (cursor == order.size()) std::shuffle(order.begin(), order.end(), rng), cursor = 0;
            picked.push_back(order[cursor++]);
        }
        builder.build(picked, batch);
        const policy::StepResult r = policy::train_step(network, optimizer, batch, learning_rate(p, step), p.threads);
        if (!std::isfinite(r.loss)) fail("train-policy: the loss became ", r.loss, " at step ", step + 1, " (try a lower --lr)");
        losses.push_back(r.loss);
        window_loss += r.loss, window_norm += r.grad_norm, ++window;
        if (window == 25 || step + 1 == p.steps) {
            const auto now = std::chrono::steady_clock::now();
            const double seconds = std::chrono::duration<double>(now - window_start).count();
            progress.done = step + 1;
            progress.loss = window_loss / static_cast<double>(window);
            progress.grad_norm = window_norm / static_cast<double>(window);
            progress.samples_per_second = static_cast<double>(window * p.batch) / std::max(1e-9, seconds);
            report();
            window_loss = window_norm = 0, window = 0, window_start = now;
        }
    }
    return losses;
}

// config.json's interp_policy.training: the recipe and the data it saw.
nlohmann::ordered_json training_record(const TrainParams& p, const Demos& demos, int64_t sentences, double final_loss) {
    nlohmann::ordered_json record = {{"seed", p.seed},
                                     {"steps", p.steps},
                                     {"batch", p.batch},
                                     {"lr", p.lr},
                                     {"weight_decay", p.adamw.weight_decay},
                                     {"embedding_std", p.embedding_std},
                                     {"lm_weight", p.lm_weight},
                                     {"demonstrations",
                                      {{"episodes_per_task", p.demos.episodes_per_task},
                                       {"first_seed", p.demos.first_seed},
                                       {"noise", p.demos.noise},
                                       {"episodes", demos.episodes},
                                       {"kept", demos.kept},
                                       {"samples", demos.size()}}},
                                     {"final_loss", final_loss}};
    if (p.text_fraction > 0)
        record["co_training_text"] = {{"fraction", p.text_fraction}, {"weight", p.text_weight}, {"sentences", sentences}};
    return record;
}

// A scratch folder for the tokenizer while the model trains, removed however the function ends.
struct ScratchDir {
    fs::path path;
    explicit ScratchDir(const std::string& near) {
        const fs::path target = fs::absolute(near);
        path = target.parent_path() / cat(".", target.filename().string(), ".vocab-", ::getpid());
        fs::create_directories(path);
    }
    ~ScratchDir() {
        std::error_code ec;
        fs::remove_all(path, ec);
    }
};

}  // namespace

policy::NetworkConfig minivla_shape() {
    return {.d_model = 128, .n_layers = 4, .n_heads = 4, .n_kv_heads = 4, .d_ff = 512, .projector_hidden = 256};
}

TrainSummary train_policy(const TrainParams& p, const std::string& out, bool replace, const TrainObserver& observe) {
    if (p.steps < 1) fail("train-policy: steps must be at least 1, not ", p.steps);
    if (p.batch < 1) fail("train-policy: batch must be at least 1, not ", p.batch);
    if (!replace && fs::exists(out) && !fs::is_empty(out))
        fail(out, ": exists and is not empty (use --force to replace it)");
    const auto start = std::chrono::steady_clock::now();
    auto elapsed = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(); };
    TrainProgress progress;
    auto report = [&] {
        if (observe) observe(progress);
    };

    std::vector<sim::Suite> suites;
    for (const std::string& name : p.demos.suites) suites.push_back(sim::Suite::open(name));
    const ObservationLayout layout = layout_for(scenes_of(suites));
    const sim::ExpertParams expert;
    const Grammar grammar = Grammar::standard(expert.fast, expert.slow);

    // 1. Demonstrations.
    progress.stage = TrainProgress::Stage::demonstrations;
    const Demos demos = collect_demos(p.demos, layout, grammar, [&](int64_t done, int64_t total) {
        progress.done = done, progress.total = total;
        report();
    });
    if (demos.size() == 0) fail("train-policy: the expert completed none of the ", demos.episodes, " demonstration episodes");

    // 2. Vocabulary, with the grammar's words as whole pieces.
    progress.stage = TrainProgress::Stage::vocabulary;
    report();
    const ScratchDir scratch(out);
    const std::string tokenizer_path = (scratch.path / "tokenizer.model").string();
    model::VocabParams vocab;
    vocab.vocab_size = p.vocab_size;
    for (const std::string& w : grammar.words()) vocab.user_symbols.push_back("\xe2\x96\x81" + w);
    const std::vector<std::string> text = p.text_fraction > 0 ? motion_sentences() : std::vector<std::string>{};
    model::vocab_train_file(tokenizer_path, vocabulary_sentences(demos, grammar, text), vocab);
    const model::Tokenizer tokenizer = model::Tokenizer::load(tokenizer_path);
    const PhraseTokens phrase = phrase_tokens(tokenizer, grammar, tokenizer_path);
    std::vector<TaskTokens> tasks;
    for (const DemoTask& t : demos.tasks) tasks.push_back({instruction_tokens(tokenizer, t.instruction)});
    std::vector<std::vector<int64_t>> texts;
    for (const std::string& t : text) texts.push_back(tokenizer.encode(t));

    // 3. The network.
    policy::NetworkConfig shape = p.network;
    shape.vocab = tokenizer.size();
    shape.n_prefix = layout.slots;
    shape.obs_dim = layout.dim();
    const BatchBuilder builder(demos, layout, tasks, phrase, texts, tokenizer.bos_id(), tokenizer.eos_id(), p.lm_weight,
                               p.text_weight);
    shape.max_positions = builder.longest();
    policy::Network<float> network(shape);
    network.init(p.seed, p.embedding_std);

    // 4. Behaviour cloning.
    progress.stage = TrainProgress::Stage::training;
    const std::vector<double> losses = behaviour_cloning(p, builder, demos.size(), static_cast<int64_t>(texts.size()),
                                                         network, progress, report);

    // 5. The folder.
    progress.stage = TrainProgress::Stage::saving;
    report();
    TrainSummary summary;
    summary.samples = demos.size();
    summary.episodes = demos.episodes;
    summary.kept = demos.kept;
    summary.parameters = static_cast<int64_t>(network.parameters().size());
    summary.vocab = shape.vocab;
    const size_t tail = std::min<size_t>(100, losses.size());
    summary.final_loss = std::accumulate(losses.end() - static_cast<long>(tail), losses.end(), 0.0) / static_cast<double>(tail);
    std::vector<std::string> suite_names;
    for (const sim::Suite& s : suites) suite_names.push_back(s.name);
    policy::SaveOptions save;
    save.tokenizer = tokenizer_path;
    save.replace = replace;
    save.policy = {{"observation", layout.to_json()},
                   {"grammar", grammar.to_json()},
                   {"suites", suite_names},
                   {"training", training_record(p, demos, static_cast<int64_t>(texts.size()), summary.final_loss)}};
    policy::network_save(network, out, save);
    summary.seconds = elapsed();
    return summary;
}

}  // namespace interp::vla
