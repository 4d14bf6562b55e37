// Suite files, seeded layouts, and the success predicates.
#include "src/sim/suite.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <random>

#include "src/core/error.h"
#include "src/core/json-file.h"

namespace interp::sim {

namespace {

const char* kind_name(PredicateKind k) {
    switch (k) {
        case PredicateKind::On: return "on";
        case PredicateKind::In: return "in";
        case PredicateKind::Open: return "open";
        case PredicateKind::Closed: return "closed";
        case PredicateKind::Lifted: return "lifted";
    }
    return "?";
}

void read_range(const nlohmann::json& j, const char* key, double out[2], const std::string& where, bool required) {
    if (!j.contains(key)) {
        if (required) fail(where, ": '", key, "' is missing (a range [low, high])");
        return;
    }
    const nlohmann::json& r = j[key];
    auto finite = [](const nlohmann::json& x) { return x.is_number() && std::isfinite(x.get<double>()); };
    if (!r.is_array() || r.size() != 2 || !finite(r[0]) || !finite(r[1]) || r[0].get<double>() > r[1].get<double>())
        fail(where, ": '", key, "' must be a range [low, high] of finite numbers");
    out[0] = r[0].get<double>();
    out[1] = r[1].get<double>();
}

Predicate read_predicate(const nlohmann::json& j, const std::string& where, const Scene& scene) {
    if (!j.is_array() || j.empty() || !j[0].is_string())
        fail(where, ": a goal must be a list like [\"on\", \"red_cube\", \"plate\"]");
    std::string kind = j[0].get<std::string>();
    Predicate p;
    size_t arity = 2;
    if (kind == "on") p.kind = PredicateKind::On, arity = 3;
    else if (kind == "in") p.kind = PredicateKind::In, arity = 3;
    else if (kind == "open") p.kind = PredicateKind::Open;
    else if (kind == "closed") p.kind = PredicateKind::Closed;
    else if (kind == "lifted") p.kind = PredicateKind::Lifted;
    else fail(where, ": unknown predicate '", kind, "' (on, in, open, closed, lifted)");
    if (j.size() != arity) fail(where, ": '", kind, "' takes ", arity - 1, arity == 3 ? " objects" : " object");
    for (size_t i = 1; i < arity; ++i)
        if (!j[i].is_string()) fail(where, ": '", kind, "' arguments must be object names");
    p.subject = j[1].get<std::string>();
    if (arity == 3) p.target = j[2].get<std::string>();
    const SceneBody& subject = scene.body(p.subject, where);
    if (arity == 3) scene.body(p.target, where);
    bool slide = subject.movable() && scene.model()->jnt_type[subject.joint] == mjJNT_SLIDE;
    if ((p.kind == PredicateKind::Open || p.kind == PredicateKind::Closed) && !slide)
        fail(where, ": '", kind, "' needs a body on a slide joint (a drawer), '", p.subject, "' is not one");
    if ((p.kind == PredicateKind::On || p.kind == PredicateKind::In || p.kind == PredicateKind::Lifted) &&
        !(subject.movable() && scene.model()->jnt_type[subject.joint] == mjJNT_FREE))
        fail(where, ": '", kind, "' needs a movable object, '", p.subject, "' is fixed");
    return p;
}

Task read_task(const nlohmann::json& j, const nlohmann::json& suite_layout, const std::string& where, const Scene& scene) {
    if (!j.is_object()) fail(where, ": a task must be an object");
    Task t;
    t.name = json_get_string(j, "name", where);
    std::string here = cat(where, " '", t.name, "'");
    t.instruction = json_get_string(j, "instruction", here);
    if (j.contains("layout") && !j["layout"].is_object()) fail(here, ": 'layout' must map object names to regions");
    nlohmann::json layout = suite_layout;  // the suite's regions, overridden object by object
    if (j.contains("layout"))
        for (const auto& [object, region] : j["layout"].items()) layout[object] = region;
    {
        for (const auto& [object, region] : layout.items()) {
            std::string at = cat(here, ": layout '", object, "'");
            const SceneBody& body = scene.body(object, here);
            if (!body.movable() || scene.model()->jnt_type[body.joint] != mjJNT_FREE) fail(at, ": not a movable object");
            if (!region.is_object()) fail(at, ": must be {\"x\": [lo, hi], \"y\": [lo, hi], \"yaw\": [lo, hi]}");
            Placement p;
            p.object = object;
            read_range(region, "x", p.x, at, true);
            read_range(region, "y", p.y, at, true);
            read_range(region, "yaw", p.yaw, at, false);
            t.layout.push_back(p);
        }
    }
    if (j.contains("joints")) {
        if (!j["joints"].is_object()) fail(here, ": 'joints' must map drawer names to positions (m)");
        for (const auto& [name, value] : j["joints"].items()) {
            const SceneBody& body = scene.body(name, here);
            if (!body.movable() || scene.model()->jnt_type[body.joint] != mjJNT_SLIDE) fail(here, ": joints '", name, "' is not a drawer");
            if (!value.is_number() || !std::isfinite(value.get<double>()) || std::fabs(value.get<double>()) > 10)
                fail(here, ": joints '", name, "' must be a finite number in [-10, 10] (m)");
            t.joints.emplace_back(name, value.get<double>());
        }
    }
    if (!j.contains("goal") || !j["goal"].is_array() || j["goal"].empty())
        fail(here, ": 'goal' must be a non-empty list of predicates");
    for (const nlohmann::json& g : j["goal"]) t.goal.push_back(read_predicate(g, here, scene));
    return t;
}

// A body's footprint as a disc: objects closer than the sum of two of these (plus a margin) may
// touch. 1.2 × the larger half-side lies between a square's inscribed and circumscribed circles
// and fits round objects (whose bounding boxes overstate them) closely.
double footprint_radius(const Env& env, int body) {
    Box b = env.box(body);
    return 0.6 * std::max(b.hi[0] - b.lo[0], b.hi[1] - b.lo[1]);
}

uint64_t name_hash(const std::string& s) {
    uint64_t h = 1469598103934665603ull;  // FNV-1a: a stable per-task stream of layouts
    for (unsigned char c : s) h = (h ^ c) * 1099511628211ull;
    return h;
}

}  // namespace

std::string Predicate::text() const {
    return target.empty() ? cat(kind_name(kind), "(", subject, ")") : cat(kind_name(kind), "(", subject, ", ", target, ")");
}

Suite Suite::load(const std::string& path) {
    nlohmann::json j = json_read_file(path);
    if (!j.is_object()) fail(path, ": a suite file must be a JSON object");
    std::string schema = json_get_string(j, "schema", path);
    if (schema != "interp.suite/1") fail(path, ": schema is '", schema, "', expected 'interp.suite/1'");
    Suite s;
    s.path = path;
    s.name = json_get_string(j, "suite", path);
    std::string scene = json_get_string(j, "scene", path);
    std::filesystem::path scene_path = scene;
    if (scene_path.is_relative()) {
        std::filesystem::path beside = std::filesystem::path(path).parent_path() / scene;
        scene_path = std::filesystem::exists(beside) ? beside : std::filesystem::path(sim_assets_dir()) / scene;
    }
    s.scene = Scene::load(scene_path.string());
    s.max_steps = static_cast<int>(json_get_int(j, "max_steps", path));
    s.eval_seeds = static_cast<int>(json_get_int(j, "eval_seeds", path));
    if (s.max_steps <= 0 || s.eval_seeds <= 0) fail(path, ": max_steps and eval_seeds must be positive");
    if (!j.contains("tasks") || !j["tasks"].is_array() || j["tasks"].empty()) fail(path, ": 'tasks' must be a non-empty list");
    nlohmann::json layout = j.value("layout", nlohmann::json::object());
    if (!layout.is_object()) fail(path, ": 'layout' must map object names to regions");
    for (size_t i = 0; i < j["tasks"].size(); ++i) {
        s.tasks.push_back(read_task(j["tasks"][i], layout, cat(path, ": task ", i), *s.scene));
        for (size_t k = 0; k + 1 < s.tasks.size(); ++k)
            if (s.tasks[k].name == s.tasks.back().name) fail(path, ": two tasks are called '", s.tasks[k].name, "'");
    }
    return s;
}

std::vector<std::string> Suite::names() { return {"spatial", "object", "goal", "long"}; }

bool Suite::is_shipped(const std::string& name) {
    const std::vector<std::string> all = names();
    return std::find(all.begin(), all.end(), name) != all.end();
}

std::string Suite::file_of(const std::string& name, const std::string& file) {
    if (!file.empty()) return file;
    if (!is_shipped(name))
        fail("unknown suite '", name, "' (spatial, object, goal, long; or --suite-file FILE)");
    return sim_suites_dir() + "/" + name + ".json";
}

Suite Suite::named(const std::string& name) { return load(file_of(name, "")); }

Suite Suite::open(const std::string& name_or_path) {
    if (name_or_path.ends_with(".json")) return load(name_or_path);
    if (!is_shipped(name_or_path))
        fail("unknown suite '", name_or_path, "' (spatial, object, goal, long, or a suite file's path ending in .json)");
    return named(name_or_path);
}

int Suite::task_index(const std::string& key) const {
    for (size_t i = 0; i < tasks.size(); ++i)
        if (tasks[i].name == key) return static_cast<int>(i);
    if (!key.empty() && std::all_of(key.begin(), key.end(), [](char c) { return c >= '0' && c <= '9'; })) {
        size_t i = std::stoul(key);
        if (i < tasks.size()) return static_cast<int>(i);
    }
    std::string list;
    for (size_t i = 0; i < tasks.size(); ++i) list += cat(i ? ", " : "", i, " ", tasks[i].name);
    fail("suite '", name, "': no task '", key, "' (", list, ")");
}

bool predicate_holds(const Predicate& p, const Env& env) {
    const Scene& scene = env.scene();
    const SceneBody& subject = scene.body(p.subject, "predicate");
    switch (p.kind) {
        case PredicateKind::Open: return env.joint_position(subject) >= 0.08;
        case PredicateKind::Closed: return env.joint_position(subject) <= 0.015;
        case PredicateKind::Lifted: return env.box(subject.body).lo[2] >= 0.10;
        case PredicateKind::On:
        case PredicateKind::In: break;
    }
    const SceneBody& target = scene.body(p.target, "predicate");
    Box a = env.box(subject.body), b = env.box(target.body);
    if (env.held(subject.body)) return false;
    double margin = p.kind == PredicateKind::On ? 0.005 : 0.01;
    for (int axis = 0; axis < 2; ++axis) {
        double c = a.centre(axis);
        if (c < b.lo[axis] + margin || c > b.hi[axis] - margin) return false;
    }
    if (p.kind == PredicateKind::On) return std::fabs(a.lo[2] - b.hi[2]) <= 0.02;
    return a.lo[2] >= b.lo[2] - 0.005 && a.centre(2) <= b.hi[2];
}

bool task_success(const Task& task, const Env& env) {
    return std::all_of(task.goal.begin(), task.goal.end(), [&](const Predicate& p) { return predicate_holds(p, env); });
}

void task_reset(const Task& task, const Suite& suite, Env& env, uint64_t seed) {
    const Scene& scene = env.scene();
    std::mt19937_64 rng(seed * 0x9E3779B97F4A7C15ull ^ name_hash(task.name));
    auto uniform = [&](const double range[2]) { return std::uniform_real_distribution<double>(range[0], range[1])(rng); };
    const mjModel* m = scene.model();
    auto is_free = [&](const SceneBody& b) { return b.movable() && m->jnt_type[b.joint] == mjJNT_FREE; };
    // Largest first, so that a cube whose spot is on the plate lands on it.
    std::vector<Placement> ordered = task.layout;
    env.reset();
    auto area = [&](const Placement& p) {
        Box b = env.box(scene.body(p.object, suite.path).body);
        return (b.hi[0] - b.lo[0]) * (b.hi[1] - b.lo[1]);
    };
    std::stable_sort(ordered.begin(), ordered.end(), [&](const Placement& a, const Placement& b) { return area(a) > area(b); });
    for (int attempt = 0; attempt < 200; ++attempt) {
        env.reset();
        for (const auto& [name, position] : task.joints) env.set_joint(scene.body(name, suite.path), position);
        std::vector<std::pair<int, int>> supports;  // (object, the movable body it stands on)
        for (const Placement& p : ordered) {
            const SceneBody& body = scene.body(p.object, suite.path);
            double x = uniform(p.x), y = uniform(p.y), yaw = uniform(p.yaw);
            // Stand it on whatever is below (table, drawer floor, plate): a ray from under the hand.
            mjtNum from[3] = {x, y, 0.30}, down[3] = {0, 0, -1};
            int geom = -1;
            env.place(body, x, y, yaw, -10.0);  // out of its own ray's way
            // Not the arm: at the start posture it hangs below the ray's origin and would catch
            // an object laid out under the hand.
            mjtNum distance = mj_ray(m, env.data(), from, down, kRayGroupsWithoutArm, 1, body.body, &geom);
            env.place(body, x, y, yaw, distance < 0 ? 0.0 : 0.30 - distance);
            if (geom >= 0) supports.emplace_back(body.body, m->geom_bodyid[geom]);
        }
        auto stacked = [&](int a, int b) {
            return std::find(supports.begin(), supports.end(), std::make_pair(a, b)) != supports.end() ||
                   std::find(supports.begin(), supports.end(), std::make_pair(b, a)) != supports.end();
        };
        bool clear = true;
        const auto& bodies = scene.bodies();
        for (size_t i = 0; i < bodies.size() && clear; ++i) {
            if (!is_free(bodies[i])) continue;
            for (size_t k = i + 1; k < bodies.size() && clear; ++k) {
                if (!is_free(bodies[k]) || stacked(bodies[i].body, bodies[k].body)) continue;
                const double* a = env.data()->xpos + 3 * bodies[i].body;
                const double* b = env.data()->xpos + 3 * bodies[k].body;
                if (std::hypot(a[0] - b[0], a[1] - b[1]) <
                    footprint_radius(env, bodies[i].body) + footprint_radius(env, bodies[k].body) + 0.01)
                    clear = false;
            }
        }
        if (clear) {
            env.settle();
            return;
        }
    }
    fail(suite.path, ": task '", task.name, "': its layout regions are too small to place the objects apart");
}

}  // namespace interp::sim
