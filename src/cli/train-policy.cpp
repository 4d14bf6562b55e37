// interp train-policy: re-create the embedded VLA (models/minivla) from nothing, vla/train.h does
// the work; this file parses options and prints progress and the summary.
#include <cstdio>

#include "src/cli/args.h"
#include "src/cli/commands.h"
#include "src/core/error.h"
#include "src/core/progress.h"
#include "src/vla/train.h"

namespace interp::cli {

namespace {

struct Options {
    std::string out;
    vla::TrainParams params;
    bool force = false, quiet = false;
};

void print_progress(const vla::TrainProgress& p, double eta_seconds) {
    using Stage = vla::TrainProgress::Stage;
    switch (p.stage) {
        case Stage::demonstrations:
            if (p.done == p.total || p.done % 50 == 0)
                std::fprintf(stderr, "train-policy: demonstrations %lld/%lld episodes\n", static_cast<long long>(p.done),
                             static_cast<long long>(p.total));
            break;
        case Stage::vocabulary: std::fprintf(stderr, "train-policy: training the vocabulary\n"); break;
        case Stage::training:
            std::fprintf(stderr, "train-policy: step %lld/%lld  loss %.4f  grad norm %.3f  %.0f samples/s  ETA %s\n",
                         static_cast<long long>(p.done), static_cast<long long>(p.total), p.loss, p.grad_norm,
                         p.samples_per_second, format_duration(eta_seconds).c_str());
            break;
        case Stage::saving: std::fprintf(stderr, "train-policy: writing the folder\n"); break;
    }
}

void run(const Options& o) {
    vla::TrainParams params = o.params;
    params.network = vla::minivla_shape();
    params.demos.threads = params.threads;
    const vla::TrainSummary s = vla::train_policy(params, o.out, o.force, [&](const vla::TrainProgress& p) {
        if (o.quiet) return;
        const double eta = p.samples_per_second > 0
                               ? static_cast<double>((p.total - p.done) * params.batch) / p.samples_per_second
                               : 0.0;
        print_progress(p, eta);
    });
    std::printf("wrote %s: %lld parameters, %lld pieces; %lld samples from %lld of %lld expert episodes; "
                "final loss %.4f; %s\n",
                o.out.c_str(), static_cast<long long>(s.parameters), static_cast<long long>(s.vocab),
                static_cast<long long>(s.samples), static_cast<long long>(s.kept), static_cast<long long>(s.episodes),
                s.final_loss, format_duration(s.seconds).c_str());
}

}  // namespace

void add_train_policy_command(CLI::App& app) {
    auto* cmd = app.add_subcommand(
        "train-policy",
        "Train the embedded vision-free VLA (models/minivla) from the scripted expert's demonstrations");
    static Options o;
    vla::TrainParams& p = o.params;
    cmd->add_option("--out", o.out, "The policy folder to write (config.json, model.safetensors, tokenizer.model)")
        ->required()
        ->check(output_path(Output::folder));
    cmd->add_option("--seed", p.seed, "Initialisation and batch order")->capture_default_str();
    add_threads_option(cmd, p.threads, "Threads of the demonstrations and the training");
    cmd->add_option("--steps", p.steps, "Optimiser steps")->capture_default_str()->check(positive());
    cmd->add_option("--batch", p.batch, "Samples (control steps) per optimiser step")
        ->capture_default_str()
        ->check(positive());
    cmd->add_option("--lr", p.lr, "Peak learning rate (warm-up, then cosine decay)")->capture_default_str();
    cmd->add_option("--weight-decay", p.adamw.weight_decay, "AdamW weight decay on the matrices")->capture_default_str();
    cmd->add_option("--embedding-std", p.embedding_std, "Initial std of the token embeddings")->capture_default_str();
    cmd->add_option("--text-fraction", p.text_fraction, "Share of each batch given to sentences about motion (co-training)")
        ->capture_default_str();
    cmd->add_option("--text-weight", p.text_weight, "Loss weight of a co-training sentence's piece")->capture_default_str();
    cmd->add_option("--lm-weight", p.lm_weight, "Loss weight of an instruction token against one action word")
        ->capture_default_str();
    cmd->add_option("--episodes", p.demos.episodes_per_task, "Expert episodes per task (training seeds 1000 and up)")
        ->capture_default_str()
        ->check(positive());
    cmd->add_option("--noise", p.demos.noise, "DART noise levels (m per step), cycled over the episodes")
        ->capture_default_str()
        ->delimiter(',');
    cmd->add_option("--suites", p.demos.suites, "Suites to learn, comma-separated: shipped names or interp.suite/1 files (*.json)")->capture_default_str()->delimiter(',');
    cmd->add_option("--vocab", p.vocab_size, "Vocabulary size in pieces")->capture_default_str();
    cmd->add_flag("--force", o.force, "Replace an existing folder");
    cmd->add_flag("-q,--quiet", o.quiet, "No progress on stderr");
    cmd->footer(
        "\nExamples:\n"
        "  interp train-policy --out models/minivla --threads 2     # the committed model\n"
        "  interp train-policy --out /tmp/small --suites goal --episodes 10 --steps 300\n");
    cmd->callback([] {
        o.params.threads = thread_count(o.params.threads);
        run(o);
    });
}

}  // namespace interp::cli
