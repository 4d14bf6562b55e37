// interp match: candidate neurons for a concept (interp/match.h), printed as a table with a
// per-layer histogram and written as interp.candidates/1 JSON.
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <map>

#include "interp/match.h"
#include "src/cli/args.h"
#include "src/cli/commands.h"
#include "src/cli/table.h"
#include "src/core/error.h"

namespace interp::cli {

void print_neuron_rows(const std::vector<Neuron>& neurons, bool with_decision) {
    std::printf("%4s %5s %7s  %s %7s %6s  %-8s %s\n", "rank", "layer", "neuron", pad("token", 10).c_str(), "cosine",
                "purity", with_decision ? "decision" : "suggest", "top tokens (probability)");
    int rank = 0;
    for (const Neuron& n : neurons) {
        std::string tokens;
        for (size_t j = 0; j < std::min<size_t>(5, n.top_tokens.size()); ++j) {
            char p[16];
            std::snprintf(p, sizeof p, "%.3g", n.top_tokens[j].prob);  // small models: 0.00214
            tokens += (tokens.empty() ? "" : "  ") + visible_piece(n.top_tokens[j].piece) + " " + p;
        }
        const char* verdict = with_decision ? verdict_name(n.decision) : n.suggest_keep ? "keep" : "reject";
        std::printf("%4d %5lld %7lld  %s %7.3f %6.2f  %-8s %s\n", ++rank, static_cast<long long>(n.layer),
                    static_cast<long long>(n.index), pad(n.matched_token, 10).c_str(), n.cosine, n.purity, verdict,
                    tokens.c_str());
    }
}

namespace {

void print_histogram(const std::vector<Neuron>& neurons) {
    std::map<int64_t, int> counts;
    for (const Neuron& n : neurons) ++counts[n.layer];
    int most = 0;
    for (const auto& [layer, count] : counts) most = std::max(most, count);
    std::printf("\ncandidates per layer\n");
    for (const auto& [layer, count] : counts)
        std::printf("  layer %3lld  %-30s %d\n", static_cast<long long>(layer),
                    std::string(std::max(1, count * 30 / std::max(1, most)), '#').c_str(), count);
}

}  // namespace

void add_match_command(CLI::App& app) {
    auto* cmd = app.add_subcommand("match", "Find the neurons nearest to a concept's tokens (k-NN by cosine over semantic "
                                            "embeddings) and write them as candidates");
    struct Options {
        std::string cache, model, concept_name, concept_file, tokens, out;
        MatchParams params;
        bool quiet = false, index = false;
    };
    static Options o;
    cmd->add_option("--cache", o.cache, "Projection cache (from interp project)")->required();
    cmd->add_option("--model", o.model, "The checkpoint the cache was computed from")->required();
    auto* named = cmd->add_option("--concept", o.concept_name, "Shipped concept: motion, height, speed, gripper");
    auto* file = cmd->add_option("--concept-file", o.concept_file, "Concept JSON file (schema in concepts/README.md)");
    auto* tokens = cmd->add_option("--tokens", o.tokens, "Ad-hoc concept: comma-separated words");
    named->excludes(file)->excludes(tokens);
    file->excludes(tokens);
    cmd->add_option("--k", o.params.k, "Nearest neurons per query")->capture_default_str();
    cmd->add_option("--token-cosine", o.params.token_cosine,
                    "Purity: a top token is on-concept when its embedding's cosine to a query reaches this")
        ->capture_default_str();
    cmd->add_option("--keep-purity", o.params.keep_purity, "Suggest keeping a candidate at this purity or more")
        ->capture_default_str();
    cmd->add_option("--keep-cosine", o.params.keep_cosine, "...and this cosine or more")->capture_default_str();
    add_threads_option(cmd, o.params.threads, "Threads");
    cmd->add_flag("--index", o.index, "Search with the hnswlib index beside the cache (interp index build) when there is one");
    cmd->add_option("-o,--out", o.out, "Write the candidates here (interp.candidates/1 JSON)")->check(output_path(Output::file));
    cmd->add_flag("-q,--quiet", o.quiet, "Print nothing but errors");
    cmd->callback([] {
        if (o.concept_name.empty() && o.concept_file.empty() && o.tokens.empty())
            usage_fail("--concept", "name a concept with --concept, --concept-file or --tokens");
        const Concept subject = !o.concept_name.empty()  ? concept_named(o.concept_name)
                                : !o.concept_file.empty() ? concept_load(o.concept_file)
                                                          : concept_from_words(o.tokens);
        model::Checkpoint ck(o.model);
        ProjectionCache cache(o.cache);
        const auto choice = o.index ? embeddings::SearchChoice::index_if_built : embeddings::SearchChoice::exact;
        if (o.index && !std::filesystem::exists(cache.path() + ".index.json"))
            warn(cat("--index: no index beside ", o.cache, " (interp index build makes one): searching exactly"));
        const auto search = search_open(choice, cache, ck, o.params.threads);
        const MatchResult m = match_concept(cache, ck, *search, subject, o.params);
        if (!o.out.empty()) candidates_write(o.out, candidates_of(m, ck, cache));
        // A word the tokenizer spells partly in bytes is rarely a word of the vocabulary: a typo
        // matches the mean of whatever pieces it falls into, so say so even under --quiet.
        for (const auto& q : m.queries) {
            std::string pieces;
            bool bytes = false;
            for (const auto& p : q.pieces) {
                pieces += (pieces.empty() ? "" : " + ") + visible_piece(p);
                bytes |= p.size() == 6 && p.rfind("<0x", 0) == 0;
            }
            if (q.split && bytes)
                warn(cat("concept word '", q.word, "' is spelled partly in bytes (", pieces, "): is it a word of this vocabulary?"));
        }
        if (o.quiet) return;
        std::printf("concept %s (%s): %zu queries\n", subject.name.c_str(), subject.source.c_str(), m.queries.size());
        for (const auto& q : m.queries) {
            std::string pieces;
            for (const auto& p : q.pieces) pieces += (pieces.empty() ? "" : " + ") + visible_piece(p);
            std::printf("  %s %s%s\n", pad(q.word, 10).c_str(), pieces.c_str(),
                        q.split ? "   (split: the query is the mean of these pieces' embeddings)" : "");
        }
        std::printf("\n%zu candidates: the %lld nearest neurons per query by cosine (%s search), over %lld neurons of layers %lld-%lld\n",
                    m.candidates.size(), static_cast<long long>(o.params.k), m.search.c_str(), static_cast<long long>(cache.rows()),
                    static_cast<long long>(cache.layer_begin()), static_cast<long long>(cache.layer_end() - 1));
        print_neuron_rows(m.candidates, false);
        print_histogram(m.candidates);
        if (!o.out.empty()) std::printf("\nwrote %s\n", o.out.c_str());
    });
}

}  // namespace interp::cli
