#include "ui/workbench.h"

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <thread>

#include <imgui.h>

#include "src/core/error.h"
#include "src/core/png.h"
#include "src/sim/suite.h"
#include "ui/backend.h"
#include "ui/evidence-panel.h"
#include "ui/panels.h"
#include "ui/step-view.h"

namespace interp::ui {

namespace fs = std::filesystem;

namespace {

std::string stem_beside(const std::string& path, const std::string& suffix) {
    fs::path p(path);
    return (p.parent_path() / (p.stem().string() + suffix)).string();
}

}  // namespace

std::string default_session_path(const std::string& candidates) { return stem_beside(candidates, ".session.json"); }
std::string default_export_path(const std::string& candidates) { return stem_beside(candidates, "-set.json"); }

void workbench_run(const WorkbenchOptions& o) {
    if (o.width < 64 || o.height < 64 || o.width > 16384 || o.height > 16384)
        fail("ui: --size ", o.width, "x", o.height, " is out of range (64 to 16384 pixels a side)");
    ScriptPlayer script;
    if (!o.script.empty()) script = ScriptPlayer::load(o.script);

    const Workspace ws(o.model, o.cache);
    State state;
    const std::string candidates =
        !o.candidates.empty() ? o.candidates : (fs::path(o.cache).parent_path() / "candidates.json").string();
    if (!o.candidates.empty() || fs::exists(candidates)) {
        Candidates c = candidates_read(candidates);
        neurons_check_fit(c.model, c.neurons, candidates, model_info(ws.checkpoint()));
        state.set_candidates(std::move(c), candidates);
    } else {  // nothing matched yet: start from an empty list for this model
        Candidates none;
        none.model = model_info(ws.checkpoint());
        state.set_candidates(std::move(none), candidates);
    }
    if (!o.out.empty()) state.set_export_path(o.out);
    const std::string session = o.session.empty() ? default_session_path(candidates) : o.session;
    if (fs::exists(session)) state.session_load(session);
    else state.set_session_path(session);
    if (state.export_path().empty()) state.set_export_path(default_export_path(candidates));
    std::unique_ptr<EvidencePanel> evidence;
    if (!o.evidence.empty()) {
        steer::Evidence e = steer::evidence_read(o.evidence);
        if (e.fingerprint != ws.checkpoint().fingerprint())
            fail(o.evidence, ": made with another model (fingerprint ", e.fingerprint, ", ", o.model, "'s is ",
                 ws.checkpoint().fingerprint(), "): run interp evidence with this one");
        evidence = std::make_unique<EvidencePanel>(std::move(e));
    }
    // The step view acts in the suite asked for, else in the evidence's, whose top steps then open in it.
    const bool episode_evidence = evidence && !evidence->evidence().text;
    const std::string evidence_suite =
        episode_evidence ? sim::Suite::file_of(evidence->evidence().suite, evidence->evidence().suite_file) : "";
    const bool suite_asked = !o.suite.empty() || !o.suite_file.empty();
    const std::string suite_file = suite_asked        ? sim::Suite::file_of(o.suite, o.suite_file)
                                   : episode_evidence ? evidence_suite
                                                      : sim::Suite::file_of("goal", "");
    std::unique_ptr<StepProbe> probe;
    if (!o.policy.empty())
        probe = std::make_unique<StepProbe>(o.policy, sim::Suite::load(suite_file), o.model, ws.checkpoint().fingerprint(),
                                            o.openvla, o.threads);
    const bool opens_evidence_steps = episode_evidence && fs::weakly_canonical(evidence_suite) == fs::weakly_canonical(suite_file);

    IMGUI_CHECKVERSION();
    ImGui::CreateContext();
    struct ContextGuard {
        ~ContextGuard() { ImGui::DestroyContext(); }
    } guard;
    ImGui::GetIO().IniFilename = nullptr;  // the session file keeps what is worth keeping
    fonts_load();
    style_apply();
    std::unique_ptr<Backend> backend = o.headless ? backend_osmesa(o.width, o.height) : backend_glfw(o.width, o.height, "interp ui");
    Panels panels(state, &ws);
    panels.set_evidence(evidence.get());
    std::unique_ptr<StepView> step_view;
    if (probe) {
        step_view = std::make_unique<StepView>(*probe, state, [&](const RgbImage& image, uintptr_t reuse) {
            return backend->texture_rgb(image, reuse);
        });
        panels.set_step_view(step_view.get(), opens_evidence_steps);
    }

    int frame = 0, after_script = 0;
    std::string status;  // the last status line printed: a terminal keeps what the status bar said
    for (;;) {
        const bool busy = step_view && step_view->busy();
        if (busy) std::this_thread::sleep_for(std::chrono::milliseconds(50));
        panels.widgets().begin_frame();
        // The script's input joins the queue before begin_frame polls the window and applies it:
        // behind what earlier frames held back, so scripted keys act in order too. It waits while
        // the step view's episode runs, as a person would.
        if (!o.script.empty() && !busy) {
            const auto select = [&](const std::string& n) { return panels.select_name(n); };
            input_queue(backend->input(), script.next_frame(panels.widgets(), select));
        }
        if (!backend->begin_frame()) {
            panels.request_quit();
            if (!panels.quitting()) backend->cancel_close();
        }
        ImGui::NewFrame();
        panels.draw();
        if (panels.status() != status) {
            status = panels.status();
            std::printf("ui: %s\n", status.c_str());
        }
        ImGui::Render();
        backend->render();
        if (!busy) ++frame;  // an episode's frames do not count towards --frames: a check waits for it
        if (script.done() && !busy) ++after_script;
        const bool last = panels.quitting() || (o.frames > 0 && frame >= o.frames) ||
                          (o.headless && o.frames == 0 && script.done() && after_script >= 3);
        if (last && !o.screenshot.empty()) {
            int w = 0, h = 0;
            const std::vector<uint8_t> rgb = backend->read_rgb(w, h);
            png_write(o.screenshot, w, h, rgb);
        }
        backend->present();
        if (last) break;
    }
    state.session_save();
}

}  // namespace interp::ui
