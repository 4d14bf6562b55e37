#include "src/steer/paper-table.h"

#include <filesystem>
#include <memory>
#include <optional>

#include "src/core/error.h"
#include "src/core/json-diff.h"
#include "src/core/json-file.h"
#include "src/core/progress.h"
#include "src/dist/cluster.h"

namespace interp::steer {

namespace {

namespace fs = std::filesystem;
using Json = nlohmann::ordered_json;

const SteerConcept kConcepts[] = {SteerConcept::height, SteerConcept::speed};

EvalInfo info_for(const PaperTableJob& job, SteerConcept quantity) {
    EvalInfo info;
    info.policy_folder = fs::absolute(job.model->dir()).lexically_normal().string();
    info.policy_fingerprint = job.model->checkpoint().fingerprint();
    info.sets = {job.set};
    info.sets[0].quantity = quantity;
    info.seeds = job.seeds;
    return info;
}

// A part made by this job's policy, set and seeds: the same header eval_json writes.
bool same_run(const Json& part, const Json& expected) {
    for (const char* key : {"policy", "sets", "seeds"})
        if (!part.contains(key) || part[key] != expected[key]) return false;
    return true;
}

// The part of `method` on `suite` (for `quantity`), read when it is there, run and written when not.
// Rank 0 alone holds the folder and says whether the part is done; the episodes are shared out
// over the ranks. Other ranks return null.
Json part(const PaperTableJob& job, const sim::Suite& suite, const PaperMethod& method, SteerConcept quantity) {
    const std::string slug = method.per_concept ? cat(concept_name(quantity), "-", method.slug) : method.slug;
    const std::string path = (fs::path(job.out_dir) / "parts" / cat(suite.name, "-", slug, ".json")).string();
    const EvalInfo info = info_for(job, quantity);
    Json existing;
    dist::collective([&] {
        if (!dist::is_root() || !fs::exists(path)) return;
        existing = eval_read(path).document;
        if (!same_run(existing, eval_json(info, {})))
            fail(path, ": made with another policy, neuron set or seeds; remove it or give another --out folder");
        if (!existing.contains("settings"))
            fail(path, ": records no settings (an earlier interp made it), so it cannot be told to fit this run; remove it");
        if (const std::string d = json_first_difference(existing["settings"], method.settings, "settings"); !d.empty())
            fail(path, ": made with other ", method.name, " settings (", d, "); remove it or give another --out folder");
    });
    if (dist::broadcast(existing.is_null() ? "run" : "done") == "done") return existing;
    PaperController controller = method.make(suite, quantity);
    const Channel channel{quantity, job.set.neurons, controller_maker(controller.spec, suite, controller.rl)};
    std::vector<int> tasks;
    for (size_t t = 0; t < suite.tasks.size(); ++t) tasks.push_back(static_cast<int>(t));
    UnitProgress progress(cat("paper table ", suite.name, " ", method.per_concept ? cat(concept_name(quantity), " ") : "", method.name),
                          tasks.size() * job.seeds.size(), static_cast<uint64_t>(suite.max_steps), "episodes", job.quiet || !dist::is_root());
    MethodRun run{method.name, &suite, evaluate_steering(*job.model, suite, tasks, job.seeds, SteerPlan{{channel}}, job.threads, &progress)};
    progress.finish();
    if (!dist::is_root()) return nullptr;
    if (controller.spec.kind == ControllerSpec::Kind::rl) controller.spec = rl_spec(controller.rl);  // rank 0 holds the files
    EvalInfo recorded = info;
    recorded.methods = {{method.name, {controller.spec}}};
    Json out = eval_json(recorded, {run});
    out["settings"] = method.settings;
    fs::create_directories(fs::path(path).parent_path());
    eval_write(path, out);
    return out;
}

// The RL controllers of one method on a suite for a concept: one per task (or one for all), read
// back where the folder has them, the others trained, a controller per rank at a time.
std::vector<RlPolicy> rl_controllers(const PaperTableJob& job, const RlTrainParams& p, bool per_task, const sim::Suite& suite,
                                     SteerConcept quantity) {
    const size_t groups = per_task ? suite.tasks.size() : 1;
    std::vector<RlJob> jobs(groups);
    std::vector<std::string> texts(groups);  // rank 0: the controllers already in the folder
    for (size_t g = 0; g < groups; ++g) {
        RlJob& j = jobs[g];
        j.meta.quantity = quantity;
        j.meta.neurons = job.set.neurons;
        j.meta.policy_fingerprint = job.model->checkpoint().fingerprint();
        j.meta.suite = suite.name;
        j.meta.task = per_task ? suite.tasks[g].name : "all";
        if (per_task) j.tasks = {static_cast<int>(g)};
        else
            for (size_t t = 0; t < suite.tasks.size(); ++t) j.tasks.push_back(static_cast<int>(t));
        const std::string name = cat(suite.name, "-", concept_name(quantity), "-", j.meta.task, p.pid_init ? "" : "-nopid", ".json");
        j.path = (fs::path(job.out_dir) / "rl" / name).string();
    }
    dist::collective([&] {
        if (!dist::is_root()) return;
        fs::create_directories(fs::path(job.out_dir) / "rl");
        for (size_t g = 0; g < groups; ++g)
            if (fs::exists(jobs[g].path)) texts[g] = read_text_file(jobs[g].path);
    });
    for (std::string& text : texts) text = dist::broadcast(text);
    std::vector<std::optional<RlPolicy>> controllers(groups);
    std::vector<RlJob> missing;
    dist::collective([&] {
        for (size_t g = 0; g < groups; ++g) {
            if (texts[g].empty()) {
                missing.push_back(jobs[g]);
                continue;
            }
            RlPolicy rl = rl_parse(texts[g], jobs[g].path);
            rl_check_fit(rl, quantity, job.set.neurons, job.model->checkpoint().fingerprint());
            if (rl.meta.lambda != p.lambda || rl.meta.iterations != p.iterations || rl.meta.seed != p.seed)
                fail(jobs[g].path, ": trained with other RL parameters (lambda ", rl.meta.lambda, ", ", rl.meta.iterations,
                     " iterations, seed ", rl.meta.seed, "); remove it or give another --out folder");
            controllers[g] = std::move(rl);
        }
    });
    if (!missing.empty()) {
        UnitProgress progress(cat("train-rl ", suite.name, " ", concept_name(quantity), p.pid_init ? "" : " (no PID init)"), missing.size(),
                              rl_job_episodes(p), "controllers", job.quiet || !dist::is_root());
        std::vector<RlPolicy> trained = train_rl_jobs(*job.model, suite, missing, p, &progress);
        progress.finish();
        for (size_t g = 0, m = 0; g < groups; ++g)
            if (!controllers[g]) controllers[g] = std::move(trained[m++]);
    }
    std::vector<RlPolicy> out;
    for (auto& c : controllers) out.push_back(std::move(*c));
    return out;
}

// What a PID row (and an RL warm start's teacher) steers with.
Json pid_settings(const PidParams& pid) {
    return {{"kp", pid.kp}, {"ki", pid.ki}, {"kd", pid.kd}, {"window", pid.window}, {"alpha_min", pid.lo}, {"alpha_max", pid.hi}};
}

}  // namespace

std::vector<PaperMethod> paper_methods(const PidParams& pid) {
    std::vector<PaperMethod> methods;
    methods.push_back({"unsteered", "unsteered", false, Json::object(), [](const sim::Suite&, SteerConcept) { return PaperController{}; }});
    for (double c : {5.0, 10.0, 20.0})
        methods.push_back({cat("C=", c), cat("static-", c), false, {{"alpha", c}}, [c](const sim::Suite&, SteerConcept) {
                               PaperController made;
                               made.spec.kind = ControllerSpec::Kind::fixed;
                               made.spec.alpha = c;
                               return made;
                           }});
    methods.push_back({"CTRL-STEER(PID)", "pid", true, {{"pid", pid_settings(pid)}}, [pid](const sim::Suite&, SteerConcept) {
                           PaperController made;
                           made.spec.kind = ControllerSpec::Kind::pid;
                           made.spec.pid = pid;
                           return made;
                       }});
    return methods;
}

PaperTable run_paper_table(const PaperTableJob& job, const std::vector<PaperMethod>& methods) {
    // Every part first (the concept-free ones once), so that a failure leaves no final file behind.
    std::vector<std::vector<std::vector<Json>>> parts(2);  // [concept][suite][method]
    for (const sim::Suite* suite : job.suites) {
        std::vector<Json> shared(methods.size());
        for (size_t m = 0; m < methods.size(); ++m)
            if (!methods[m].per_concept) shared[m] = part(job, *suite, methods[m], SteerConcept::height);
        for (int c = 0; c < 2; ++c) {
            std::vector<Json>& row = parts[c].emplace_back();
            for (size_t m = 0; m < methods.size(); ++m)
                row.push_back(methods[m].per_concept ? part(job, *suite, methods[m], kConcepts[c]) : shared[m]);
        }
    }
    PaperTable table;
    if (!dist::is_root()) return table;
    for (int c = 0; c < 2; ++c)
        for (size_t s = 0; s < job.suites.size(); ++s) {
            // A resumed job joins parts that earlier runs made: each part says how it was made and
            // what steered it, before the episodes as in every eval file.
            Json methods = Json::array(), made = Json::array(), episodes = Json::array();
            for (const Json& p : parts[c][s]) {
                for (const Json& e : p["episodes"]) episodes.push_back(e);
                for (const Json& m : p.value("methods", Json::array())) methods.push_back(m);
                const std::string method = p["summary"].empty() ? "" : p["summary"][0].value("method", "");
                made.push_back({{"method", method}, {"provenance", p.value("provenance", Json::object())}});
            }
            Json header = eval_json(info_for(job, kConcepts[c]), {}), merged;
            for (auto& [key, value] : header.items()) {
                if (key == "episodes") {
                    merged["methods"] = std::move(methods);
                    merged["parts"] = std::move(made);
                    merged["episodes"] = std::move(episodes);
                } else {
                    merged[key] = std::move(value);
                }
            }
            const std::string path = (fs::path(job.out_dir) / cat(concept_name(kConcepts[c]), "-", job.suites[s]->name, ".json")).string();
            // The summary is recomputed over every method's episodes, so that each is paired with the unsteered part.
            EvalFile file = eval_from_json(std::move(merged), path);
            eval_set_summary(file.document, episode_records(file));
            eval_write(path, file.document);
            table.files.push_back(std::move(file));
        }
    return table;
}

std::vector<PaperMethod> paper_rl_methods(const PaperTableJob& job, const RlTrainParams& params, bool per_task, bool ablation) {
    std::vector<PaperMethod> methods;
    for (bool pid_init : {true, false}) {
        if (!pid_init && !ablation) continue;
        RlTrainParams p = params;
        p.pid_init = pid_init;
        p.threads = job.threads;
        auto make = [&job, p, per_task](const sim::Suite& suite, SteerConcept quantity) {
            PaperController made;
            made.spec.kind = ControllerSpec::Kind::rl;
            made.rl = rl_controllers(job, p, per_task, suite, quantity);
            for (const RlPolicy& rl : made.rl) made.spec.rl.push_back({rl.meta.task, rl.path, ""});
            return made;
        };
        Json settings = {{"lambda", p.lambda}, {"iterations", p.iterations}, {"episodes_per_iteration", p.episodes_per_iteration},
                         {"pid_warm_start", p.pid_init}, {"seed", p.seed}, {"per_task", per_task}};
        if (p.pid_init) settings["warm_episodes"] = p.imitation_episodes, settings["pid"] = pid_settings(p.pid);
        methods.push_back({pid_init ? "CTRL-STEER(RL)" : "RL (no PID init)", pid_init ? "rl" : "rl-nopid", true, std::move(settings), make});
    }
    return methods;
}

}  // namespace interp::steer
