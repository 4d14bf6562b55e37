// Task suites: LIBERO's four splits rebuilt on our scenes (src/sim/suites/<name>.json).
//
// A suite file names its scene, its episode length and its tasks. A task has an English
// instruction, where each object starts (a region on the table and a yaw range, sampled from the
// episode's seed; the suite's "layout" holds the regions its tasks share, a task's own "layout"
// overrides them object by object), the drawers' initial positions, and a goal: a conjunction of
// predicates on the physics state, checked after every control step. Evaluation uses the fixed
// seeds 0 ... eval_seeds-1 of each task. Objects are laid out largest footprint first, each on
// whatever surface lies under its spot (the table, a plate, a drawer's floor).
//
//   {"schema": "interp.suite/1", "suite": "goal", "scene": "goal.xml", "max_steps": 300,
//    "eval_seeds": 50,
//    "layout": {"red_cube": {"x": [0.46, 0.56], "y": [0.04, 0.12], "yaw": [-0.4, 0.4]}},
//    "tasks": [{"name": "open_drawer", "instruction": "open the drawer",
//               "joints": {"drawer": 0.0},
//               "goal": [["open", "drawer"]]}]}
//
// Predicates (sizes from the bodies' collision geoms, in metres):
//   ["on", a, b]     a rests on b: a's centre above b's top face, a's bottom within 2 cm of it, a let go
//   ["in", a, c]     a is inside container c: centre within c's walls, below c's rim, a let go
//   ["open", d]      drawer d is pulled out at least 8 cm;   ["closed", d]: at most 1.5 cm
//   ["lifted", a]    a's bottom is at least 10 cm above the table
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "src/sim/env.h"
#include "src/sim/scene.h"

namespace interp::sim {

enum class PredicateKind { On, In, Open, Closed, Lifted };

struct Predicate {
    PredicateKind kind = PredicateKind::On;
    std::string subject, target;  // target is empty for open / closed / lifted
    std::string text() const;     // "on(red_cube, plate)"
};

struct Placement {
    std::string object;
    double x[2] = {0, 0}, y[2] = {0, 0}, yaw[2] = {0, 0};
    std::string on;  // optional support body (placed on its top face instead of the table)
};

struct Task {
    std::string name, instruction;
    std::vector<Placement> layout;
    std::vector<std::pair<std::string, double>> joints;  // slide joints set at reset (m)
    std::vector<Predicate> goal;
};

struct Suite {
    std::string name, path;
    std::shared_ptr<const Scene> scene;
    int max_steps = 300;
    int eval_seeds = 50;
    std::vector<Task> tasks;

    // Loads `path` (a suite file) and its scene; throws Error naming the file and the entry at fault.
    static Suite load(const std::string& path);
    // The suite called `name` among the shipped ones (spatial, object, goal, long).
    static Suite named(const std::string& name);
    // A shipped suite's name, or a suite file's path (anything ending in .json).
    static Suite open(const std::string& name_or_path);
    // The file a command's `--suite NAME` / `--suite-file FILE` choose: FILE when given, else the
    // shipped suite's. Throws Error for an unknown name. chosen() loads it.
    static std::string file_of(const std::string& name, const std::string& file);
    static Suite chosen(const std::string& name, const std::string& file) { return load(file_of(name, file)); }
    static std::vector<std::string> names();
    static bool is_shipped(const std::string& name);

    // The task called `name`, or by 0-based index given as digits; throws Error listing the tasks.
    int task_index(const std::string& name_or_index) const;
};

// True when `p` holds in the env's current state.
bool predicate_holds(const Predicate& p, const Env& env);
bool task_success(const Task& task, const Env& env);

// Resets the env and lays out the task's objects from `seed` (deterministic), then lets them settle.
// Throws Error when the layout cannot be placed without overlaps.
void task_reset(const Task& task, const Suite& suite, Env& env, uint64_t seed);

}  // namespace interp::sim
