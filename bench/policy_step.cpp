// bench/policy_step: the embedded policy's cost per control step (issue #13's budget: 2 ms on one
// core) on a model of its shape. One step is what the policy runs through the engine: one forward
// over BOS, the observation's prefix vectors, the instruction and a separator, given as input
// embeddings, then the action phrase's words one at a time through the KV cache, each returning
// the last position's logits. The floor is the step's FLOPs (every matrix product, attention and
// lm_head included) at the single-thread sgemm rate measured in the same run.
//
// A policy folder (config.json with "interp_policy", as interp train-policy writes) is run as it
// acts instead: whole closed-loop episodes of a suite on one core, each step's VlaPolicy::act
// (encoding, projector, forward, phrase) timed beside the simulator's share (sim::Env::step, the
// success check and the next observation), and the whole episodes' control steps per second.
// Budget (issue #13): act <= 2 ms, whole episodes >= 200 steps/s per core. Not a test.
//
//   build/bench/policy_step [MODEL_DIR ...] [--prefix K] [--instruction N] [--words N] [--repeats R]
//                           [--suite S] [--episodes N]
//   (default models: synthetic 4 layers x d_model 128 x d_ff 512, 4 heads, 1024 pieces, written as
//    f32 and bf16 under build/bench-models/; --suite, default goal, and --episodes, default 1 per
//    task, for policy folders)
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include <cblas.h>

#include <CLI/CLI.hpp>

#include "bench/median.h"
#include "src/core/error.h"
#include "src/model/engine.h"
#include "src/model/synth.h"
#include "src/policy/network-file.h"
#include "src/sim/rollout.h"
#include "src/vla/policy.h"
#include "src/core/provenance.h"

using namespace interp;
using namespace interp::model;

namespace {

struct StepShape {
    int64_t prefix = 8;        // observation vectors after BOS
    int64_t instruction = 15;  // instruction tokens, the separator included
    int64_t words = 5;         // action-phrase words fed one at a time
};

// FLOPs of one step: per position, every projection (2 x its weights), attention over the
// positions up to it (scores and weighted sum, 2 x 2 x len x head_dim per head), and lm_head for
// each call's last position.
double step_flops(const LlamaConfig& c, int64_t vocab_rows, const StepShape& s) {
    const double qdim = double(c.n_heads * c.head_dim), kvdim = double(c.n_kv_heads * c.head_dim);
    const double per_position = 2.0 * c.d_model * (2 * qdim + 2 * kvdim) + 2.0 * 3 * c.d_model * c.d_ff;
    const int64_t T = 1 + s.prefix + s.instruction + s.words;
    double flops = 0;
    for (int64_t p = 0; p < T; ++p) flops += c.n_layers * (per_position + 4.0 * double(p + 1) * qdim);
    return flops + 2.0 * c.d_model * double(vocab_rows) * double(1 + s.words);
}

std::string synthetic(const std::string& dir, DType dtype) {
    if (!std::filesystem::exists(dir)) {
        SynthParams p;
        p.layers = 4;
        p.d_model = 128;
        p.d_ff = 512;
        p.n_heads = 4;
        p.vocab = 1024;
        p.dtype = dtype;
        p.quiet = true;
        std::filesystem::create_directories(std::filesystem::path(dir).parent_path());
        synth_write(dir, p, true);
    }
    return dir;
}

double median(std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
}

double percentile_95(std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[std::min(v.size() - 1, v.size() * 95 / 100)];
}

using Clock = std::chrono::steady_clock;
double seconds(Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double>(b - a).count(); }

// Whole episodes of `suite` with the policy folder's model on this thread: `episodes` of them,
// task after task (seed k for the task's k-th), every step timed.
void time_policy_folder(const std::string& dir, const std::string& suite_name, int episodes) {
    const vla::VlaModel model(dir);
    const sim::Suite suite = sim::Suite::named(suite_name);
    model.check_suite(suite);
    sim::Env env(*suite.scene);
    std::vector<double> act_s, sim_s;
    double wall = 0;
    int64_t steps = 0, successes = 0;
    for (int e = 0; e < episodes; ++e) {
        const sim::Task& task = suite.tasks[e % suite.tasks.size()];
        vla::VlaPolicy policy(model, task.instruction);
        // The simulator's share of a step: from the action's return to the next call for one.
        Clock::time_point acted{};
        auto timed = [&](const sim::Observation& observation) {
            const auto start = Clock::now();
            if (acted != Clock::time_point{}) sim_s.push_back(seconds(acted, start));
            const sim::Action action = policy.act(observation);
            acted = Clock::now();
            act_s.push_back(seconds(start, acted));
            return action;
        };
        const auto start = Clock::now();
        const sim::EpisodeResult result = sim::run_episode(suite, task, env, static_cast<uint64_t>(e / suite.tasks.size()), timed);
        const auto end = Clock::now();
        sim_s.push_back(seconds(acted, end));
        wall += seconds(start, end);
        steps += result.steps();
        successes += result.success;
    }
    const double act_ms = median(act_s) * 1e3, rate = double(steps) / wall;
    std::printf("%-22s %-8s %8d %8lld %9.3f %9.3f %9.4f %10.1f %8s %8s  (%lld successes)\n",
                std::filesystem::path(dir).filename().c_str(), suite.name.c_str(), episodes, static_cast<long long>(steps), act_ms,
                percentile_95(act_s) * 1e3, median(sim_s) * 1e3, rate, act_ms <= 2.0 ? "<= 2 ms" : "OVER",
                rate >= 200 ? ">= 200/s" : "UNDER", static_cast<long long>(successes));
}

bool is_policy_folder(const std::string& dir) {
    return std::filesystem::exists(std::filesystem::path(dir) / "config.json") && !policy::network_policy_config(dir).empty();
}

}  // namespace

int main(int argc, char** argv) {
    StepShape shape;
    int repeats = 301, episodes = 0;
    std::string suite = "goal";
    std::vector<std::string> dirs, policies, given;
    CLI::App app("bench/policy_step: a policy step (prompt, phrase) and whole episodes, against the sgemm rate and the 2 ms budget");
    app.add_option("DIR", given, "Checkpoints (a step of that shape) or policy folders (whole episodes)");
    app.add_option("--prefix", shape.prefix, "Observation vectors of the prompt")->capture_default_str();
    app.add_option("--instruction", shape.instruction, "Instruction tokens of the prompt")->capture_default_str();
    app.add_option("--words", shape.words, "Phrase tokens decoded")->capture_default_str();
    app.add_option("--repeats", repeats, "Steps timed per checkpoint")->capture_default_str();
    app.add_option("--episodes", episodes, "Episodes per policy folder (0: one per task)")->capture_default_str();
    app.add_option("--suite", suite, "Suite of the episodes")->capture_default_str();
    CLI11_PARSE(app, argc, argv);
    std::printf("CPU: %s\n", interp::cpu_name().c_str());
    for (const std::string& a : given) (is_policy_folder(a) ? policies : dirs).push_back(a);
    if (!policies.empty()) {
        openblas_set_num_threads(1);
        std::printf("policy folders: whole episodes on 1 thread; act = VlaPolicy::act (encode, projector, forward, phrase), "
                    "sim = Env::step + success check + observe\n");
        std::printf("%-22s %-8s %8s %8s %9s %9s %9s %10s %8s %8s\n", "model", "suite", "episodes", "steps", "act ms",
                    "act p95", "sim ms", "steps/s", "budget", "rate");
        try {
            for (const auto& dir : policies)
                time_policy_folder(dir, suite, episodes > 0 ? episodes : static_cast<int>(sim::Suite::named(suite).tasks.size()));
        } catch (const Error& e) {
            std::fprintf(stderr, "policy_step: %s\n", e.what());
            return 1;
        }
        std::printf("(act ms, sim ms: medians over every step; steps/s: control steps over the episodes' whole wall time)\n");
        if (dirs.empty()) return 0;
    }
    if (dirs.empty())
        dirs = {synthetic("build/bench-models/policy-4x128-f32", DType::F32),
                synthetic("build/bench-models/policy-4x128-bf16", DType::BF16)};

    // The single-thread sgemm rate, at a shape large enough to reach it (384 x 384 x 384), timed
    // between the steps so that both see the same load on a shared machine.
    const int n = 384;
    std::vector<float> a(n * n, 0.5f), b(n * n, 0.25f), c(n * n);
    auto sgemm = [&] {
        openblas_set_num_threads(1);
        cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasTrans, n, n, n, 1.0f, a.data(), n, b.data(), n, 0.0f, c.data(), n);
    };
    const double gemm_flops = 2.0 * n * n * n;
    std::printf("floor: sgemm %d x %d x %d, 1 thread (OpenBLAS core %s), timed between the steps\n", n, n, n,
                openblas_get_corename());
    std::printf("step: BOS + %lld prefix vectors + %lld instruction tokens in one forward, then %lld cached words; "
                "median of %d steps, 1 thread\n",
                static_cast<long long>(shape.prefix), static_cast<long long>(shape.instruction),
                static_cast<long long>(shape.words), repeats);
    std::printf("%-22s %5s %7s %9s %9s %10s %9s %9s %9s %6s %8s\n", "model", "dtype", "MFLOP", "sgemm", "floor ms",
                "prefill ms", "word ms", "step ms", "GFLOP/s", "ratio", "budget");

    for (const auto& dir : dirs) {
        Checkpoint ck(dir);
        Engine engine(ck, 1);
        const LlamaConfig& cfg = ck.config();
        const int64_t d = cfg.d_model;
        // The first forward's rows: BOS, prefix vectors (the projector's output, here fixed
        // values of an embedding's scale), instruction tokens; then the words' ids.
        std::vector<float> rows = engine.embed({1});
        for (int64_t k = 0; k < shape.prefix; ++k)
            for (int64_t i = 0; i < d; ++i) rows.push_back(0.02f * float((k * 31 + i * 7) % 13) - 0.12f);
        std::vector<int64_t> instruction(shape.instruction);
        for (int64_t t = 0; t < shape.instruction; ++t) instruction[t] = 3 + (t * 37) % 900;
        const std::vector<float> tokens = engine.embed(instruction);
        rows.insert(rows.end(), tokens.begin(), tokens.end());

        EngineState st = engine.new_state();
        double prefill_s = 0, words_s = 0;
        auto step = [&] {
            st.position = 0;
            const auto t0 = std::chrono::steady_clock::now();
            engine.forward_embeddings(st, rows, false);
            const auto t1 = std::chrono::steady_clock::now();
            for (int64_t w = 0; w < shape.words; ++w) engine.forward(st, {10 + w}, false);
            const auto t2 = std::chrono::steady_clock::now();
            prefill_s = std::chrono::duration<double>(t1 - t0).count();
            words_s = std::chrono::duration<double>(t2 - t1).count();
        };
        for (int i = 0; i < 20; ++i) step(), sgemm();  // warm the caches and the allocator
        std::vector<double> prefills, words, steps, gemms;
        for (int i = 0; i < repeats; ++i) {
            step();
            prefills.push_back(prefill_s);
            words.push_back(words_s);
            steps.push_back(prefill_s + words_s);
            gemms.push_back(bench::median_seconds(1, sgemm));
        }
        const double step_s = median(steps);
        const double gemm_rate = gemm_flops / median(gemms);
        const double flops = step_flops(cfg, ck.lm_head().rows(), shape), floor_s = flops / gemm_rate;
        std::printf("%-22s %5s %7.2f %9.1f %9.3f %10.3f %9.4f %9.3f %9.1f %6.2f %8s\n",
                    std::filesystem::path(dir).filename().c_str(), std::string(dtype_name(ck.dtype())).c_str(), flops / 1e6,
                    gemm_rate / 1e9, floor_s * 1e3, median(prefills) * 1e3, median(words) / shape.words * 1e3, step_s * 1e3,
                    flops / step_s / 1e9, step_s / floor_s, step_s <= 2e-3 ? "<= 2 ms" : "OVER");
    }
    std::printf("(sgemm: GFLOP/s, median over the run; floor: the step's FLOPs at that rate; ratio: step time over the\n"
                " floor; prefill ms and word ms are medians of their own, word ms per word)\n");
    return 0;
}
