#include "src/steer/evidence-frames.h"

#include <algorithm>

#include "src/core/error.h"
#include "src/core/progress.h"
#include "src/sim/camera.h"
#include "src/sim/rollout.h"
#include "src/steer/evidence.h"

namespace interp::steer {

std::map<EvidenceStepKey, RgbImage> evidence_frames(const vla::PolicyModel& model, const Evidence& evidence,
                                                    const std::vector<EvidenceStepKey>& steps, int width, int height, bool quiet) {
    std::map<EvidenceStepKey, RgbImage> frames;
    if (steps.empty()) return frames;
    const sim::Suite suite = sim::Suite::chosen(evidence.suite, evidence.suite_file);
    model.check_suite(suite);
    std::map<size_t, std::vector<size_t>> by_episode;
    for (const auto& [episode, step] : steps) {
        if (episode >= evidence.episodes.size() || !evidence.episodes[episode].has_step(step))
            fail(evidence.path, ": no step ", step, " in episode ", episode);
        by_episode[episode].push_back(step);
    }
    uint64_t total = 0;  // control steps to replay (an OpenVLA episode's take minutes at 7B)
    for (auto& [episode, chosen] : by_episode) {
        std::sort(chosen.begin(), chosen.end());
        total += chosen.back() + 1;
    }
    Progress progress(cat("frames of ", steps.size(), " top steps: replaying ", by_episode.size(), " episodes"), total, "steps", 1.0,
                      quiet);
    sim::Camera camera(*suite.scene, width, height);
    for (auto& [episode, chosen] : by_episode) {
        const EvidenceEpisode& ep = evidence.episodes[episode];
        const sim::Task& task = suite.tasks[suite.task_index(ep.task_name)];
        sim::Env env(*suite.scene);
        const std::unique_ptr<vla::PolicyRun> run = model.start(task.instruction);
        sim::run_episode_until(
            suite, task, env, ep.seed,
            [&](const sim::Observation& observation) {
                const size_t t = static_cast<size_t>(observation.step);
                const bool wanted = std::binary_search(chosen.begin(), chosen.end(), t);
                if (wanted) frames[{episode, t}] = camera.render(env);
                const sim::Action action = run->act(observation, env);
                if (wanted) {
                    const size_t i = t - ep.first_step;  // has_step: t >= first_step
                    if (run->said() != ep.phrase[i] || evidence_command(action.dx) != ep.command_m[i][0] ||
                        evidence_command(action.dy) != ep.command_m[i][1] || evidence_command(action.dz) != ep.command_m[i][2])
                        fail(evidence.path, ": episode ", episode, " (", ep.task_name, " seed ", ep.seed, ") step ", t,
                             ": the policy acts otherwise than when the evidence was made (another policy or simulator?)");
                }
                progress.advance();
                return action;
            },
            static_cast<int>(chosen.back()));
    }
    progress.finish();
    return frames;
}

}  // namespace interp::steer
