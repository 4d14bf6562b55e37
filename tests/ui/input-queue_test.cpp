// The input queue: events applied to ImGuiIO one transition of a key or button a frame, in order;
// and the panels, drawn through the headless backend, acting on keys pressed and released with no
// frame in between (ImGui 1.86 alone never sees such a key down).
#include "ui/input-queue.h"

#include <doctest/doctest.h>
#include <imgui.h>

#include "helpers.h"
#include "src/core/json-file.h"
#include "ui/backend.h"
#include "ui/panels.h"
#include "ui/script.h"

using namespace interp;
using namespace interp::ui;

namespace {

// A frame's input taken from the queue and written into ImGuiIO, as the backends do; how many
// events it took.
size_t apply(InputQueue& q, ImGuiIO& io) {
    const InputState& s = q.next_frame();
    input_apply(s, io);
    return s.events;
}

// What a frame's NewFrame/EndFrame would clear, for tests that apply to a bare ImGuiIO.
void end_frame(ImGuiIO& io) {
    io.InputQueueCharacters.resize(0);
    io.MouseWheel = io.MouseWheelH = 0;
}

std::vector<ImWchar> characters(const ImGuiIO& io) { return {io.InputQueueCharacters.begin(), io.InputQueueCharacters.end()}; }

// Three candidates of model "fp:a" in cosine order.
Candidates three_candidates() {
    using json = nlohmann::ordered_json;
    json neurons = json::array();
    const struct {
        int layer, index;
        double cosine;
    } rows[] = {{9, 117, 0.99}, {4, 3, 0.90}, {12, 610, 0.80}};
    int rank = 0;
    for (const auto& r : rows)
        neurons.push_back({{"rank", ++rank}, {"layer", r.layer}, {"index", r.index}, {"flat", r.layer * 1024 + r.index},
                           {"matched_token", "up"}, {"cosine", r.cosine}, {"cosines", {{"\xe2\x96\x81up", r.cosine}}},
                           {"purity", 0.9}, {"suggested", "keep"},
                           {"top_tokens", {{{"id", 7 + rank}, {"piece", "\xe2\x96\x81up"}, {"p", 0.5}, {"on_concept", true}}}}});
    const json j = {{"schema", "interp.candidates/1"}, {"model", {{"fingerprint", "fp:a"}}}, {"neurons", neurons}};
    return candidates_from_json(j, "c.json");
}

// The panels without a model, drawn through the OSMesa backend frame by frame, with a session
// and an export path in a temporary folder.
struct Headless {
    test::TempDir dir;
    State state;
    std::unique_ptr<Backend> backend;
    std::unique_ptr<Panels> panels;
    Headless() {
        state.set_candidates(three_candidates(), (dir / "c.json").string());
        state.set_session_path((dir / "s.json").string());
        state.set_export_path((dir / "set.json").string());
        ImGui::CreateContext();
        ImGui::GetIO().IniFilename = nullptr;
        fonts_load();
        style_apply();
        backend = backend_osmesa(900, 600);
        panels = std::make_unique<Panels>(state, nullptr);
        frame();  // the first layout
    }
    ~Headless() {
        panels.reset();
        backend.reset();
        ImGui::DestroyContext();
    }
    InputQueue& queue() { return backend->input(); }
    void frame() {
        panels->widgets().begin_frame();
        backend->begin_frame();
        ImGui::NewFrame();
        panels->draw();
        ImGui::Render();
    }
    // Frames until the queue is empty (and one more, for what the last one applied); how many.
    int drain() {
        int n = 0;
        while (!queue().empty() && n < 100) frame(), ++n;
        frame();
        return n + 1;
    }
    // The key's press and release, queued together: no frame in between.
    void tap(int code) {
        queue().key(code, true);
        queue().key(code, false);
    }
    void tap_ctrl(int code) {
        queue().key(key::left_control, true);
        tap(code);
        queue().key(key::left_control, false);
    }
};

}  // namespace

TEST_CASE("ui input queue: a press and its release in one frame become two frames — order kept, nothing lost") {
    ImGuiIO io;
    InputQueue q;
    // Ctrl+E as xdotool sends it: ctrl down, E down, E up, ctrl up, all before the next frame.
    q.key(key::left_control, true);
    q.key('E', true);
    q.key('E', false);
    q.key(key::left_control, false);
    CHECK(q.pending() == 4);
    CHECK(apply(q, io) == 2);  // stops at E's release: a second transition of E
    CHECK((io.KeysDown['E'] && io.KeyCtrl));
    CHECK(q.pending() == 2);
    CHECK(apply(q, io) == 2);
    CHECK((!io.KeysDown['E'] && !io.KeyCtrl && q.empty()));
    CHECK(apply(q, io) == 0);

    // A press repeated (GLFW's auto-repeat) or a release never pressed changes nothing: dropped.
    q.key('K', true);
    q.key('K', true);
    q.key('U', false);
    q.key(-1, true);
    q.key(InputQueue::kKeys, true);
    CHECK(q.pending() == 1);
    apply(q, io);
    CHECK(io.KeysDown['K']);
    q.key('K', false);
    apply(q, io);

    // Two taps of one key in one frame: down, up, down, up over four frames.
    q.key(key::down, true), q.key(key::down, false), q.key(key::down, true), q.key(key::down, false);
    std::vector<bool> seen;
    while (!q.empty()) apply(q, io), seen.push_back(io.KeysDown[key::down]);
    CHECK(seen == std::vector<bool>{true, false, true, false});

    // Typing "ab": the characters wait behind the key that was held back, so they keep their order.
    q.key('A', true), q.character('a'), q.key('A', false), q.key('B', true), q.character('b'), q.key('B', false);
    apply(q, io);
    CHECK((io.KeysDown['A'] && characters(io) == std::vector<ImWchar>{'a'}));
    end_frame(io);
    apply(q, io);
    CHECK((!io.KeysDown['A'] && io.KeysDown['B'] && characters(io) == std::vector<ImWchar>{'b'}));
    end_frame(io);
    apply(q, io);
    CHECK((q.empty() && !io.KeysDown['B'] && characters(io).empty()));

    // Ctrl pressed just after E: E is pressed without it, Ctrl comes a frame later.
    q.key('E', true), q.key(key::right_control, true), q.key('E', false), q.key(key::right_control, false);
    apply(q, io);
    CHECK((io.KeysDown['E'] && !io.KeyCtrl));
    apply(q, io);
    CHECK((!io.KeysDown['E'] && io.KeyCtrl));
    apply(q, io);
    CHECK((!io.KeyCtrl && q.empty()));
}

TEST_CASE("ui input queue: mouse clicks land where they were made — text, scroll, modifiers, and the state it owns") {
    ImGuiIO io;
    InputQueue q;
    apply(q, io);
    CHECK(io.MousePos.x == -FLT_MAX);  // no mouse until one moves
    // Move, press, move, release, all in one frame: the press at (10, 20), the release at (30, 40).
    q.mouse_pos(10, 20), q.mouse_button(0, true), q.mouse_pos(30, 40), q.mouse_button(0, false);
    CHECK(apply(q, io) == 2);
    CHECK((io.MousePos.x == 10 && io.MousePos.y == 20 && io.MouseDown[0]));
    CHECK(apply(q, io) == 2);
    CHECK((io.MousePos.x == 30 && io.MousePos.y == 40 && !io.MouseDown[0]));
    q.mouse_pos(30, 40);  // not a move
    q.mouse_button(InputQueue::kButtons, true);
    CHECK(q.empty());
    q.mouse_gone();
    q.scroll(0, 1), q.scroll(0.5f, 2);
    apply(q, io);
    CHECK((io.MousePos.x == -FLT_MAX && io.MouseWheel == 3 && io.MouseWheelH == 0.5f));
    end_frame(io);

    // UTF-8 text as code points; a bad byte is one replacement character.
    q.text("a\xc2\xb7\xe2\x9c\x93\xff" "b\xe2\x9c");
    apply(q, io);
    CHECK(characters(io) == std::vector<ImWchar>{'a', 0xB7, 0x2713, 0xFFFD, 'b', 0xFFFD, 0xFFFD});
    end_frame(io);

    // A modifier held before the window had the keyboard: a key event's mods bring it in, and out.
    q.modifiers(true, false, false, false);
    CHECK(q.key_queued_down(key::left_control));
    CHECK_FALSE(q.state().keys[key::left_control]);
    q.modifiers(true, false, false, false);  // already down: nothing more
    CHECK(q.pending() == 1);
    apply(q, io);
    CHECK(io.KeyCtrl);
    q.key(key::right_control, true);
    q.modifiers(false, true, false, false);  // ctrl up (both keys), shift down
    apply(q, io);
    apply(q, io);
    CHECK((!io.KeyCtrl && io.KeyShift && q.empty()));

    // The queue owns the state it writes: whatever else set a key or button is overwritten.
    io.KeysDown['X'] = true, io.MouseDown[1] = true;
    apply(q, io);
    CHECK((!io.KeysDown['X'] && !io.MouseDown[1] && io.KeyShift));
}

TEST_CASE("ui input queue: a scripted frame becomes the events of a person's key press, spread over two frames") {
    ImGuiIO io;
    InputQueue q;
    InputFrame f;
    f.mouse_set = true, f.mouse_x = 5, f.mouse_y = 6;
    f.key = 'E', f.ctrl = true, f.shift = true;
    f.text = "hi";
    input_queue(q, f);
    CHECK(q.pending() == 1 + 6 + 2);  // the move; shift, ctrl, E down and up; two characters
    apply(q, io);
    CHECK((io.KeysDown['E'] && io.KeyCtrl && io.KeyShift && io.MousePos.x == 5 && characters(io).empty()));
    end_frame(io);
    apply(q, io);
    CHECK((!io.KeysDown['E'] && !io.KeyCtrl && !io.KeyShift && characters(io) == std::vector<ImWchar>{'h', 'i'}));
    CHECK(q.empty());
    input_queue(q, InputFrame{});  // no move, button stays up: nothing to record
    CHECK(q.empty());
}

TEST_CASE("ui input queue: K pressed and released within one frame keeps the selected candidate — two Down taps move two rows") {
    Headless h;
    REQUIRE(h.panels->select_name("L9:117"));
    h.frame();
    h.tap('K');  // down and up, no frame in between
    h.frame();
    CHECK(h.state.rows()[0].decision == Verdict::keep);
    CHECK(h.queue().pending() == 1);  // K's release, held back a frame
    h.drain();
    CHECK(h.state.rows()[0].decision == Verdict::keep);
    CHECK(h.state.count(Verdict::keep) == 1);
    CHECK(h.state.unexported_changes());

    // Each tap acts once: two taps of Down in one frame go two rows down, not one and not more.
    h.tap(key::down);
    h.tap(key::down);
    h.drain();
    CHECK(h.state.selected_position() == 2);
    h.tap('D');
    h.drain();
    CHECK(h.state.rows()[2].decision == Verdict::reject);
    CHECK(h.state.count(Verdict::undecided) == 1);
}

TEST_CASE("ui input queue: select a row, then K and Ctrl+E down and up with no frame between — the decision is exported") {
    Headless h;
    REQUIRE(h.panels->select_name("L4:3"));
    // All of it before the next frame, as a quick hand or xdotool sends it.
    h.tap('K');
    h.tap_ctrl('E');
    CHECK(h.queue().pending() == 6);
    CHECK(h.drain() <= 5);
    CHECK(h.state.rows()[1].decision == Verdict::keep);
    CHECK_FALSE(h.state.unexported_changes());
    CHECK(h.panels->status().find("exported 1 neuron to ") == 0);
    REQUIRE(test::fs::exists(h.dir / "set.json"));
    const auto set = json_read_file((h.dir / "set.json").string());
    REQUIRE(set["neurons"].size() == 1);
    CHECK((set["neurons"][0]["layer"] == 4 && set["neurons"][0]["index"] == 3));
    REQUIRE(set["manual_decisions"].size() == 1);
    CHECK(set["manual_decisions"][0]["decision"] == "keep");
    const auto session = json_read_file((h.dir / "s.json").string());
    CHECK(session["unexported_changes"] == false);

    // With the export up to date, Ctrl+Q tapped within a frame quits at once.
    CHECK_FALSE(h.panels->quitting());
    h.tap_ctrl('Q');
    h.drain();
    CHECK(h.panels->quitting());
}
