// `interp ui`: opens the model, cache, candidates and session, then runs the panels in a window
// (GLFW) or offscreen (OSMesa, --headless), replaying a script when given one, and writes a
// screenshot and the session at the end. The CLI file is a thin layer over this.
#pragma once

#include <string>

#include "src/vla/policy-model.h"

namespace interp::ui {

struct WorkbenchOptions {
    std::string model, cache;
    std::string candidates;  // default: candidates.json beside the cache (started empty when missing)
    std::string session;     // default: CANDIDATES stem + ".session.json" beside the candidates
    std::string out;         // exported set; default: the session's, else CANDIDATES stem + "-set.json"
    std::string evidence;    // interp evidence's file: the neuron window's Evidence tab
    std::string policy;      // the policy whose language model is `model` (embedded or OpenVLA): the Step view tab
    std::string suite, suite_file;  // the step view's (--suite NAME / --suite-file FILE); default: the evidence's, else goal
    vla::OpenVlaOptions openvla;  // how an OpenVLA policy is run
    int threads = 0;              // of an OpenVLA policy's forward passes (0: every core)
    std::string script;      // scripted input (ui/script.h)
    std::string screenshot;  // PNG of the last frame
    bool headless = false;
    int width = 1280, height = 800;
    int frames = 0;          // stop after this many frames, a step view episode's not counted (0: headless, when the script is done; window, when closed)
};

// Throws Error for bad input (files, a session of another model, evidence or a policy made with
// another model, a script target that is missing).
void workbench_run(const WorkbenchOptions& options);

// The default paths derived from a candidates file: "dir/c.session.json" and "dir/c-set.json".
std::string default_session_path(const std::string& candidates);
std::string default_export_path(const std::string& candidates);

}  // namespace interp::ui
