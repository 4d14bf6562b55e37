// interp ui: the interactive workbench for curating candidates (ui/workbench.h), in a window or
// headless through OSMesa with scripted input and a screenshot.
#include <cstdio>

#include "src/cli/args.h"
#include "src/cli/commands.h"
#include "src/cli/openvla-options.h"
#include "src/core/error.h"
#include "ui/workbench.h"

namespace interp::cli {

void add_ui_command(CLI::App& app) {
    auto* cmd = app.add_subcommand(
        "ui", "Workbench: read each candidate's top tokens, keep or drop it with a reason, search neurons by token, export "
              "the neuron set. Decisions autosave to the session file.");
    cmd->footer(
        "Keys: Up/Down PageUp/PageDown Home/End move; K keep; D drop (then type the reason, Enter); U undecide; R edit the "
        "reason; N next undecided; / filter; Ctrl+F token search; Ctrl+E export; Ctrl+S save; Ctrl+Q quit.\n"
        "Script (--script): a JSON list of events replayed frame by frame, e.g.\n"
        "  [{\"select\": \"L9:117\"}, {\"click\": \"Drop\"}, {\"type\": \"too many colours\"}, {\"key\": \"Enter\"},\n"
        "   {\"click\": \"L10:802\"}, {\"key\": \"K\"}, {\"key\": \"Ctrl+E\"}, {\"wait\": 2}]\n"
        "  click LABEL (buttons, list rows \"L9:117\", fields \"Reason\" \"Filter\" \"Token\" \"Concept tokens\"), select NEURON,\n"
        "  type TEXT (into the focused field), key NAME (letter, Enter, Escape, Tab, Up, Down, ..., Ctrl+E), wait FRAMES.\n");
    static ui::WorkbenchOptions o;
    static std::string size = "1280x800";
    cmd->add_option("--model", o.model, "The checkpoint")->required();
    cmd->add_option("--cache", o.cache, "Its projection cache (interp project); an index beside it (interp index build) is used")->required();
    cmd->add_option("--candidates", o.candidates, "Candidates to curate (interp match); default: candidates.json beside the cache");
    cmd->add_option("--session", o.session, "Session file (decisions, autosaved); default: CANDIDATES.session.json");
    cmd->add_option("-o,--out", o.out, "Neuron set written by Export (Ctrl+E); default: CANDIDATES-set.json")
        ->check(output_path(Output::file));
    cmd->add_option("--evidence", o.evidence, "Activation evidence (interp evidence) for the neuron window's Evidence tab");
    auto* policy = cmd->add_option("--policy", o.policy, "The policy whose language model is --model (models/minivla, or the OpenVLA checkpoint "
                                          "itself): the Step view tab runs it, attributes a step and steers it");
    // The step view's options act on its policy: without one they would be silently ignored.
    auto* suite = cmd->add_option("--suite", o.suite, "The step view's suite (spatial, object, goal, long; default: the "
                                                      "--evidence's, else goal)")->needs(policy);
    cmd->add_option("--suite-file", o.suite_file, "The step view's suite from a file of your own (interp.suite/1, see "
                                                  "src/sim/suite.h)")->excludes(suite)->needs(policy);
    cmd->add_option("--threads", o.threads, "Threads of an OpenVLA policy's forward passes (default: every core)")->check(non_negative())->needs(policy);
    for (CLI::Option* option : add_openvla_options(cmd, o.openvla, "With an OpenVLA --policy")) option->needs(policy);
    cmd->add_flag("--headless", o.headless, "Render offscreen through OSMesa: no display needed");
    cmd->add_option("--script", o.script, "Replay scripted input events (JSON list, see below)");
    cmd->add_option("--screenshot", o.screenshot, "Write the last frame as an RGB PNG")->check(output_path(Output::file));
    cmd->add_option("--size", size, "Window or offscreen size, WIDTHxHEIGHT")->capture_default_str();
    cmd->add_option("--frames", o.frames, "Stop after this many frames, not counting those while a Step view episode runs "
                                          "(default: headless, when the script is done)");
    cmd->callback([] {
        const Size window = parse_size("--size", size);
        o.width = window.width, o.height = window.height;
        ui::workbench_run(o);
    });
}

}  // namespace interp::cli
