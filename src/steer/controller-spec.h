// A controller as an evaluation file records it: enough to make the same controller again (for
// `interp reproduce`), and what a person reads to know what steered.
//
//   {"kind": "none"}
//   {"kind": "static", "alpha": 20}
//   {"kind": "pid", "kp", "ki", "kd", "lo", "hi", "window", "file": PATH}     (file: tuned gains, if any)
//   {"kind": "rl", "files": [{"task": "all" | TASK, "path": PATH, "xxh3": HEX}]}
//
// An RL controller is one file for every task ("all") or one per task (the paper table's); the
// files' hashes say whether a file is still the one that steered.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "src/sim/suite.h"
#include "src/steer/controller.h"
#include "src/steer/rl.h"
#include "src/steer/runner.h"

namespace interp::steer {

struct RlFileRef {
    std::string task;  // "all" or a task's name
    std::string path;  // absolute
    std::string xxh3;  // of the file's bytes
};

struct ControllerSpec {
    enum class Kind { none, fixed, pid, rl } kind = Kind::none;
    double alpha = 0;      // fixed
    PidParams pid;         // pid: the gains it ran with
    std::string pid_file;  // pid: the tuned gains' file (interp tune-pid), "" for given gains
    std::vector<RlFileRef> rl;
};

// The RL spec of loaded controllers (their files hashed now).
ControllerSpec rl_spec(const std::vector<RlPolicy>& controllers);

nlohmann::ordered_json controller_spec_json(const ControllerSpec& spec);
// Throws Error "FILE: AT.field: what is wrong" on a malformed record.
ControllerSpec controller_spec_from_json(const nlohmann::ordered_json& j, const std::string& file, const std::string& at);

// The controllers of an evaluation's episodes. RL controllers are given loaded, one per file of
// `spec.rl` in its order; each task takes its own file, or the "all" one.
ControllerMaker controller_maker(const ControllerSpec& spec, const sim::Suite& suite, const std::vector<RlPolicy>& rl = {});

// A method of an evaluation: its name as the tables print it and one controller per channel.
struct MethodSpec {
    std::string method;
    std::vector<ControllerSpec> controllers;
};

}  // namespace interp::steer
