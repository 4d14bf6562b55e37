#include "src/steer/reproduce.h"

#include <algorithm>
#include <filesystem>
#include <map>
#include <memory>
#include <tuple>

#include "src/core/error.h"
#include "src/core/hash.h"
#include "src/core/json-diff.h"
#include "src/core/threads.h"

namespace interp::steer {

namespace {

using Json = nlohmann::ordered_json;

// The neurons must exist in the policy the episodes run with.
void check_neurons(const std::vector<model::NeuronId>& ids, const model::LlamaConfig& c, const std::string& path, const std::string& what,
                   const std::string& folder) {
    for (const model::NeuronId& n : ids)
        if (n.layer < 0 || n.layer >= c.n_layers || n.index < 0 || n.index >= c.d_ff)
            fail(path, ": ", what, " names neuron L", n.layer, ":", n.index, ", which ", folder, " lacks (", c.n_layers, " layers of ",
                 c.d_ff, " neurons)");
}

}  // namespace

bool EvalReproduction::identical() const {
    if (!inputs_changed.empty() || !summary_difference.empty()) return false;
    for (const EpisodeCheck& e : episodes)
        if (!e.difference.empty()) return false;
    return true;
}

std::vector<size_t> spread_sample(size_t total, size_t n) {
    std::vector<size_t> out;
    if (n == 0 || n >= total) {
        for (size_t i = 0; i < total; ++i) out.push_back(i);
        return out;
    }
    for (size_t i = 0; i < n; ++i) out.push_back(n == 1 ? 0 : i * (total - 1) / (n - 1));
    return out;
}

EvalReproduction reproduce_eval(const EvalFile& file, const EvalInfo& info, const ReproduceParams& params) {
    EvalReproduction out;
    out.policy_folder = params.policy.empty() ? info.policy_folder : params.policy;
    // The sampled episodes, in groups of one suite, method, set (or control) and concept, each group
    // run as one farm. The concept is the episode's own first channel's: a paper table's speed file
    // holds the unsteered and static rows it shares with the height file, run for height.
    const Json& recorded = file.document.at("episodes");
    std::map<std::tuple<std::string, std::string, int, std::string>, std::vector<size_t>> groups;
    for (size_t i : spread_sample(file.episodes.size(), params.episodes)) {
        const EvalEpisode& e = file.episodes[i];
        if (e.task < 0) fail(file.path, ": episodes[", i, "] records no task");
        if (e.control >= static_cast<int>(info.controls.size()))
            fail(file.path, ": episodes[", i, "].control is ", e.control, ", but the file has ", info.controls.size(), " control sets");
        const Json& channels = recorded.at(i).contains("channels") ? recorded.at(i)["channels"] : Json::array();
        const std::string concept_of =
            channels.is_array() && !channels.empty() && channels[0].is_object() ? channels[0].value("concept", "") : "";
        groups[{e.suite, e.method, e.control, concept_of}].push_back(i);
    }
    size_t largest = 0;
    for (const auto& [key, indices] : groups) largest = std::max(largest, indices.size());
    // One process runs each group (steer::run_episodes), --threads of its episodes at a time.
    const std::unique_ptr<vla::PolicyModel> model =
        vla::policy_open(out.policy_folder, info.openvla, threads_each(std::min<int64_t>(params.threads, static_cast<int64_t>(largest))));
    const std::string now = model->checkpoint().fingerprint();
    if (now != info.policy_fingerprint)
        out.inputs_changed.push_back(cat("policy: the file was made with ", info.policy_fingerprint, "; ", out.policy_folder, " is ", now));
    const model::LlamaConfig& config = model->checkpoint().config();
    for (size_t i = 0; i < info.sets.size(); ++i) check_neurons(info.sets[i].neurons, config, file.path, cat("sets[", i, "]"), out.policy_folder);
    for (size_t i = 0; i < info.controls.size(); ++i)
        check_neurons(info.controls[i], config, file.path, cat("controls.sets[", i, "]"), out.policy_folder);

    // The RL controllers each method steered with, read once, each file checked against its hash.
    std::map<std::string, std::vector<std::vector<RlPolicy>>> rl;  // method -> per channel
    for (const MethodSpec& m : info.methods) {
        auto& per_channel = rl[m.method];
        for (const ControllerSpec& c : m.controllers) {
            std::vector<RlPolicy>& loaded = per_channel.emplace_back();
            for (const RlFileRef& f : c.rl) {
                if (!std::filesystem::is_regular_file(f.path))
                    fail(file.path, ": method ", m.method, " steered with the RL controller ", f.path, ", which is not there now");
                const std::string hash = "xxh3:" + hex64(file_hash(f.path));
                if (!f.xxh3.empty() && hash != f.xxh3)
                    out.inputs_changed.push_back(cat("RL controller ", f.path, ": ", f.xxh3, " when the file was made, ", hash, " now"));
                loaded.push_back(rl_load(f.path));
            }
        }
    }
    auto method_of = [&](const std::string& name) -> const MethodSpec& {
        for (const MethodSpec& m : info.methods)
            if (m.method == name) return m;
        fail(file.path, ": episodes of method '", name, "', which 'methods' does not record");
    };

    std::map<std::string, sim::Suite> suites;
    auto suite_of = [&](const std::string& name) -> const sim::Suite& {
        auto it = suites.find(name);
        if (it == suites.end()) {
            if (info.suite_file.empty() && !sim::Suite::is_shipped(name))
                fail(file.path, ": episodes of suite '", name, "', which is no shipped suite, and no suite_file is recorded");
            sim::Suite s = sim::Suite::chosen(name, info.suite_file);
            if (s.name != name) fail(file.path, ": episodes of suite '", name, "', but ", info.suite_file, " holds ", s.name);
            model->check_suite(s);
            it = suites.emplace(name, std::move(s)).first;
        }
        return it->second;
    };
    for (const auto& [key, indices] : groups) {
        const auto& [suite_name, method, control, concept_of] = key;
        EvalInfo as_run = info;
        if (const auto quantity = concept_from_name(concept_of); quantity && !as_run.sets.empty()) as_run.sets[0].quantity = *quantity;
        const sim::Suite& suite = suite_of(suite_name);
        const MethodSpec& spec = method_of(method);
        std::vector<ControllerMaker> makers;
        for (size_t c = 0; c < spec.controllers.size(); ++c) makers.push_back(controller_maker(spec.controllers[c], suite, rl[method][c]));
        std::vector<EpisodeKey> keys;
        for (size_t i : indices) {
            const EvalEpisode& e = file.episodes[i];
            if (e.task >= static_cast<int64_t>(suite.tasks.size()))
                fail(file.path, ": episodes[", i, "].task is ", e.task, ", but the ", suite.name, " suite has ", suite.tasks.size(), " tasks");
            keys.push_back({static_cast<int>(e.task), e.seed});
        }
        const std::vector<SteeredEpisode> ran =
            run_episodes(*model, suite, keys, eval_plan(as_run, makers, control), params.threads, [&](size_t, const SteeredEpisode&) {
                if (params.on_episode) params.on_episode();
            });
        const MethodRun run{method, &suite, {}, control};
        for (size_t k = 0; k < indices.size(); ++k) {
            const EvalEpisode& e = file.episodes[indices[k]];
            Json was = recorded.at(indices[k]);
            was.erase("timing_s");  // wall-clock time, which no rerun reproduces
            EpisodeCheck check{indices[k], e.suite, e.method, e.task_name, e.control, e.seed, ""};
            check.difference = json_first_difference(was, eval_episode_json(as_run, run, ran[k]));
            out.episodes.push_back(std::move(check));
        }
    }
    std::sort(out.episodes.begin(), out.episodes.end(), [](const EpisodeCheck& a, const EpisodeCheck& b) { return a.index < b.index; });

    // The summaries follow from the episodes, or were edited.
    Json summary = Json::object();
    eval_set_summary(summary, episode_records(file));
    for (const char* key : {"summary", "null"}) {
        Json written = file.document.contains(key) ? file.document[key] : Json::array();
        for (Json& row : written)
            if (row.is_object()) row.erase("timing_ms_per_step");  // wall-clock time (--timings)
        const Json follows = summary.contains(key) ? summary[key] : Json::array();
        if (std::string d = json_first_difference(written, follows, key); !d.empty()) {
            out.summary_difference = d + " (what the file's episodes give)";
            break;
        }
    }
    return out;
}

}  // namespace interp::steer
