// interp synth OUT_DIR: write a synthetic LLaMA checkpoint with planted concept neurons, the
// fixture of tests, benchmarks and the README's demo. See src/model/synth.h for what is planted.
#include <cstdio>

#include "src/cli/args.h"
#include "src/cli/commands.h"
#include "src/core/error.h"
#include "src/model/synth.h"

namespace interp::cli {

void add_synth_command(CLI::App& app) {
    auto* cmd = app.add_subcommand("synth", "Write a synthetic LLaMA checkpoint (HF layout) with planted concept neurons");
    struct Options {
        std::string out, preset = "tiny", dtype, layout, plant;
        int64_t layers = 0, d_model = 0, d_ff = 0, heads = 0, kv_heads = 0, vocab = 0;
        int shards = 0;
        uint64_t seed = 0;
        bool tie = false, force = false, quiet = false;
    };
    static Options o;
    cmd->add_option("OUT_DIR", o.out, "Folder to create")->required()->check(output_path(Output::folder));
    cmd->add_option("--preset", o.preset, "Starting shape: tiny (4 x 64 x 256, 1024 pieces, f32) or openvla-7b "
                                          "(32 x 4096 x 11008, 32000 pieces padded to 32064, bf16, 3 shards)")
        ->check(CLI::IsMember({"tiny", "openvla-7b"}))
        ->capture_default_str();
    cmd->add_option("--layers", o.layers, "Transformer layers (overrides the preset)");
    cmd->add_option("--d-model", o.d_model, "Hidden size");
    cmd->add_option("--d-ff", o.d_ff, "FFN intermediate size (neurons per layer)");
    cmd->add_option("--heads", o.heads, "Attention heads");
    cmd->add_option("--kv-heads", o.kv_heads, "Key/value heads (grouped-query attention; default: --heads)");
    cmd->add_option("--vocab", o.vocab, "Tokenizer pieces (400 or more)");
    cmd->add_option("--dtype", o.dtype, "Weight dtype")->check(CLI::IsMember({"f32", "f16", "bf16"}));
    cmd->add_option("--shards", o.shards, "Number of safetensors shards (more than 1 writes an index)");
    cmd->add_option("--layout", o.layout,
                    "llama, or openvla ('language_model.' prefix, LLaMA config under text_config, padded vocabulary)")
        ->check(CLI::IsMember({"llama", "openvla"}));
    cmd->add_flag("--tie", o.tie, "Tie lm_head to embed_tokens (no lm_head tensor)");
    cmd->add_option("--seed", o.seed, "Random seed")->capture_default_str();
    cmd->add_option("--plant", o.plant,
                    "Planted neurons: WORD[+WORD...]@LAYER:NEURON, comma-separated (up@3:17,down@5:2,up+lift@6:0)");
    cmd->add_flag("--force", o.force, "Replace OUT_DIR if it exists");
    cmd->add_flag("-q,--quiet", o.quiet, "No progress output");
    cmd->callback([] {
        model::SynthParams p = model::synth_preset(o.preset);
        if (o.layers) p.layers = o.layers;
        if (o.d_model) p.d_model = o.d_model;
        if (o.d_ff) p.d_ff = o.d_ff;
        if (o.heads) p.n_heads = o.heads;
        if (o.kv_heads) p.n_kv_heads = o.kv_heads;
        if (o.vocab) p.vocab = o.vocab;
        if (o.shards) p.shards = o.shards;
        if (!o.dtype.empty()) p.dtype = o.dtype == "bf16" ? DType::BF16 : o.dtype == "f16" ? DType::F16 : DType::F32;
        if (!o.layout.empty()) p.layout = o.layout == "openvla" ? model::SynthLayout::openvla : model::SynthLayout::llama;
        p.tie_embeddings = o.tie;
        p.seed = o.seed;
        try {
            p.plants = model::synth_parse_plants(o.plant);
        } catch (const Error& e) {
            throw CLI::ValidationError(e.what());  // a malformed --plant is bad usage (exit 2)
        }
        p.quiet = o.quiet;
        model::synth_write(o.out, p, o.force);
        if (!o.quiet)
            std::fprintf(stderr, "synth: wrote %s (%lld layers, d_model %lld, d_ff %lld, %zu planted neurons)\n",
                         o.out.c_str(), static_cast<long long>(p.layers), static_cast<long long>(p.d_model),
                         static_cast<long long>(p.d_ff), p.plants.size());
    });
}

}  // namespace interp::cli
