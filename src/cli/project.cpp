// interp project MODEL_DIR --out CACHE.safetensors: the vocabulary projection of every FFN neuron
// (interp/projection.h), saved as a projection cache (interp/projection-cache.h).
#include <cstdio>
#include <optional>

#include "interp/projection-cache.h"
#include "src/cli/args.h"
#include "src/cli/commands.h"
#include "src/core/error.h"
#include "src/core/stats.h"
#include "src/dist/cluster.h"

namespace interp::cli {

namespace {

// How peaked the projections came out: the median and largest top-1 probability beside uniform.
// A model that keeps its output scale in model.norm (a small one trained with weight decay, say)
// has value vectors small beside lm_head, and its raw projections are nearly uniform; the line
// says so and names the reading that fits such a model.
void print_sharpness(const std::string& cache_path, int64_t vocab, bool final_norm) {
    const ProjectionCache cache(cache_path);
    std::vector<double> top1(static_cast<size_t>(cache.rows()));
    for (int64_t r = 0; r < cache.rows(); ++r) top1[static_cast<size_t>(r)] = cache.topk_prob(r, 0);
    const double median = percentile_linear(top1, 50), largest = percentile_linear(top1, 100), uniform = 1.0 / double(vocab);
    std::fprintf(stderr, "project: top-1 probability median %.3g, largest %.3g (uniform over %lld tokens: %.3g)\n", median,
                 largest, static_cast<long long>(vocab), uniform);
    if (!final_norm && median < 4 * uniform)
        std::fprintf(stderr,
                     "project: the projections are nearly uniform: the value vectors are small beside lm_head. If the model keeps\n"
                     "         its scale in model.norm, --final-norm reads them through it, as the model reads its last layer\n");
}

}  // namespace

void add_project_command(CLI::App& app) {
    auto* cmd = app.add_subcommand("project", "Project every FFN neuron's value vector into vocabulary space (top-k tokens, "
                                              "log-sum-exp, semantic embedding) and save a projection cache");
    struct Options {
        std::string model, out, layers, unembed = "lm_head", store_sem = "none", kernel = "auto";
        int k = 20, threads = 0;
        bool final_norm = false, resume = false, quiet = false;
    };
    static Options o;
    cmd->add_option("MODEL_DIR", o.model, "Checkpoint folder")->required();
    cmd->add_option("-o,--out", o.out, "Projection cache to write (safetensors)")->required()->check(output_path(Output::file));
    cmd->add_option("--k", o.k, "Top tokens kept per neuron")->capture_default_str()->check(CLI::Range(1, 1000));
    cmd->add_option("--layers", o.layers, "Layers to project, A-B inclusive or A (default: all)");
    add_threads_option(cmd, o.threads, "Threads");
    cmd->add_flag("--final-norm", o.final_norm, "Apply model.norm (final RMSNorm) to value vectors before the unembedding");
    cmd->add_option("--unembed", o.unembed, "Matrix that reads value vectors into the vocabulary")
        ->check(CLI::IsMember({"lm_head", "embed_tokens"}))
        ->capture_default_str();
    cmd->add_option("--store-sem", o.store_sem, "Also store the semantic embeddings themselves (their norms always are)")
        ->check(CLI::IsMember({"none", "f16", "f32"}))
        ->capture_default_str();
    cmd->add_option("--kernel", o.kernel, "Matrix product: auto (bf16 for BF16 weights on AVX512-BF16 CPUs), f32, bf16")
        ->check(CLI::IsMember({"auto", "f32", "bf16"}))
        ->capture_default_str();
    cmd->add_flag("--resume", o.resume, "Continue an interrupted run from the layers it finished (OUT.parts/)");
    cmd->add_flag("-q,--quiet", o.quiet, "No progress output");
    cmd->footer("\nUnder mpirun or srun the layers are shared out over the ranks (each reads MODEL_DIR at the same path);\n"
                "rank 0 writes the cache, the same bytes as one process writes.");
    cmd->callback([] {
        std::optional<model::Checkpoint> opened;
        dist::collective([&] { opened.emplace(o.model); });
        const model::Checkpoint& ck = *opened;
        // The projection reads only down_proj, lm_head, embed_tokens and model.norm, which such a
        // model has as usual; the forward pass (forward, the policy) refuses it.
        if (!ck.forward_refusal().empty())
            warn(cat(ck.forward_refusal(), "; the forward pass refuses this model, but project reads only down_proj, "
                                           "lm_head, embed_tokens and model.norm, and goes on"));
        ProjectionCacheParams p;
        p.projection.k = o.k;
        p.projection.threads = o.threads;
        p.projection.final_norm = o.final_norm;
        p.projection.unembed = o.unembed == "embed_tokens" ? Unembed::embed_tokens : Unembed::lm_head;
        p.projection.kernel = o.kernel == "f32"    ? ProjectionKernel::f32
                              : o.kernel == "bf16" ? ProjectionKernel::bf16
                                                   : ProjectionKernel::automatic;
        p.store_sem = o.store_sem == "f16" ? SemStorage::f16 : o.store_sem == "f32" ? SemStorage::f32 : SemStorage::none;
        if (!o.layers.empty()) {
            const IndexRange layers = parse_range("--layers", o.layers);
            p.layer_begin = layers.begin, p.layer_end = layers.end;
        }
        p.resume = o.resume;
        p.quiet = o.quiet;
        projection_cache_write(ck, o.out, p);
        if (!o.quiet && dist::is_root()) {
            std::fprintf(stderr, "project: wrote %s\n", o.out.c_str());
            print_sharpness(o.out, ck.config().vocab_size, o.final_norm);
        }
    });
}

}  // namespace interp::cli
