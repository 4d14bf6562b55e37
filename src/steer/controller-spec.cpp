#include "src/steer/controller-spec.h"

#include <filesystem>

#include "src/core/error.h"
#include "src/core/hash.h"
#include "src/core/json-fields.h"

namespace interp::steer {

ControllerSpec rl_spec(const std::vector<RlPolicy>& controllers) {
    ControllerSpec s;
    s.kind = ControllerSpec::Kind::rl;
    for (const RlPolicy& c : controllers)
        s.rl.push_back({c.meta.task, std::filesystem::absolute(c.path).lexically_normal().string(), "xxh3:" + hex64(file_hash(c.path))});
    return s;
}

nlohmann::ordered_json controller_spec_json(const ControllerSpec& s) {
    using Json = nlohmann::ordered_json;
    switch (s.kind) {
        case ControllerSpec::Kind::none: return {{"kind", "none"}};
        case ControllerSpec::Kind::fixed: return {{"kind", "static"}, {"alpha", s.alpha}};
        case ControllerSpec::Kind::pid: {
            Json j = {{"kind", "pid"}, {"kp", s.pid.kp}, {"ki", s.pid.ki}, {"kd", s.pid.kd},
                      {"lo", s.pid.lo}, {"hi", s.pid.hi}, {"window", s.pid.window}};
            if (!s.pid_file.empty()) j["file"] = s.pid_file;
            return j;
        }
        case ControllerSpec::Kind::rl: {
            Json files = Json::array();
            for (const RlFileRef& f : s.rl) files.push_back({{"task", f.task}, {"path", f.path}, {"xxh3", f.xxh3}});
            return {{"kind", "rl"}, {"files", std::move(files)}};
        }
    }
    return {};
}

ControllerSpec controller_spec_from_json(const nlohmann::ordered_json& j, const std::string& file, const std::string& at) {
    const JsonFields f(j, file, at);
    ControllerSpec s;
    const std::string kind = f.text("kind");
    if (kind == "none") return s;
    if (kind == "static") {
        s.kind = ControllerSpec::Kind::fixed;
        s.alpha = f.number("alpha", -kAnyFinite, kAnyFinite);
    } else if (kind == "pid") {
        s.kind = ControllerSpec::Kind::pid;
        s.pid.kp = f.number("kp", -kAnyFinite, kAnyFinite);
        s.pid.ki = f.number("ki", -kAnyFinite, kAnyFinite);
        s.pid.kd = f.number("kd", -kAnyFinite, kAnyFinite);
        s.pid.lo = f.number("lo", -kAnyFinite, kAnyFinite);
        s.pid.hi = f.number("hi", s.pid.lo, kAnyFinite);
        s.pid.window = static_cast<int>(f.integer("window", 1, 1 << 20));
        s.pid_file = f.text("file", "");
    } else if (kind == "rl") {
        s.kind = ControllerSpec::Kind::rl;
        f.each("files", true, [&](const nlohmann::ordered_json& e, const std::string& where) {
            const JsonFields r(e, file, where);
            s.rl.push_back({r.text("task"), r.text("path"), r.text("xxh3", "")});
        });
        if (s.rl.empty()) f.wrong(f.name("files"), "an RL controller needs its file");
    } else {
        f.wrong(f.name("kind"), cat("'", kind, "' is not a controller: none, static, pid or rl"));
    }
    return s;
}

ControllerMaker controller_maker(const ControllerSpec& s, const sim::Suite& suite, const std::vector<RlPolicy>& rl) {
    switch (s.kind) {
        case ControllerSpec::Kind::none: return [](int, uint64_t) { return std::make_unique<NoSteering>(); };
        case ControllerSpec::Kind::fixed: return [c = s.alpha](int, uint64_t) { return std::make_unique<StaticController>(c); };
        case ControllerSpec::Kind::pid: return [pid = s.pid](int, uint64_t) { return std::make_unique<PidController>(pid); };
        case ControllerSpec::Kind::rl: break;
    }
    if (rl.size() != s.rl.size()) fail("internal error: ", s.rl.size(), " RL files recorded, ", rl.size(), " loaded");
    // Per task, its own file's controller, else the one for every task.
    std::vector<ControllerMaker> per_task(suite.tasks.size());
    for (size_t t = 0; t < suite.tasks.size(); ++t)
        for (size_t i = 0; i < s.rl.size(); ++i)
            if (s.rl[i].task == suite.tasks[t].name || (s.rl[i].task == "all" && !per_task[t])) per_task[t] = rl_controller_maker(rl[i]);
    return [per_task, suite_name = suite.name](int task, uint64_t seed) {
        if (!per_task.at(task)) fail("no RL controller was trained for task ", task, " of the ", suite_name, " suite");
        return per_task[task](task, seed);
    };
}

}  // namespace interp::steer
