// Scripted input: parsing, key names, and the frames each event becomes.
#include "ui/script.h"

#include <doctest/doctest.h>

#include "helpers.h"
#include "ui/backend.h"

using namespace interp::ui;

TEST_CASE("ui script: key names, events frame by frame, missing targets named") {
    int code = 0;
    bool ctrl = false, shift = false;
    CHECK((key_parse("Ctrl+E", code, ctrl, shift) && code == 'E' && ctrl && !shift));
    CHECK((key_parse("d", code, ctrl, shift) && code == 'D' && !ctrl));
    CHECK((key_parse("Enter", code, ctrl, shift) && code == key::enter));
    CHECK((key_parse("shift+Tab", code, ctrl, shift) && code == key::tab && shift));
    CHECK_FALSE(key_parse("Hyper", code, ctrl, shift));

    test::TempDir dir;
    const auto path = (dir / "s.json").string();
    test::write_file(path, R"([{"click": "Drop"}, {"type": "why"}, {"key": "Ctrl+E"}, {"select": "L9:117"}, {"wait": 2}])");
    ScriptPlayer p = ScriptPlayer::load(path);
    CHECK(p.size() == 5);
    WidgetMap w;
    w.record("Drop", {10, 20, 30, 40});
    w.begin_frame();
    std::string selected;
    auto select = [&](const std::string& n) { selected = n; return n == "L9:117"; };
    InputFrame f = p.next_frame(w, select);  // click: move, press, release
    CHECK((f.mouse_x == 20 && f.mouse_y == 30 && !f.mouse_down));
    CHECK(p.next_frame(w, select).mouse_down);
    CHECK_FALSE(p.next_frame(w, select).mouse_down);
    CHECK(p.next_frame(w, select).text.empty());  // type: a frame for the focus, then the text
    CHECK(p.next_frame(w, select).text == "why");
    f = p.next_frame(w, select);
    CHECK((f.key == 'E' && f.ctrl));
    CHECK(p.next_frame(w, select).key == 0);
    p.next_frame(w, select);
    CHECK(selected == "L9:117");
    p.next_frame(w, select);
    CHECK_FALSE(p.done());
    p.next_frame(w, select);
    CHECK(p.done());

    test::write_file(path, R"([{"wait": 1}, {"click": "Dropp"}])");
    p = ScriptPlayer::load(path);
    p.next_frame(w, select);
    for (int frame = 0; frame < 10; ++frame) p.next_frame(w, select);  // a click waits 10 frames for its label
    std::string err = test::error_of([&] { p.next_frame(w, select); });
    CHECK(err.find(path + ": event 2: no widget labelled 'Dropp' on screen after 10 frames") == 0);
    // A label that appears while the click waits is clicked.
    test::write_file(path, R"([{"click": "Late"}])");
    p = ScriptPlayer::load(path);
    CHECK_FALSE(p.next_frame(w, select).mouse_down);
    CHECK_FALSE(p.next_frame(w, select).mouse_down);
    w.begin_frame();
    w.record("Late", {100, 100, 110, 120});
    w.begin_frame();
    f = p.next_frame(w, select);
    CHECK((f.mouse_x == 105 && f.mouse_y == 110 && !f.mouse_down));
    CHECK(p.next_frame(w, select).mouse_down);
    test::write_file(path, R"([{"select": "L1:1"}])");
    p = ScriptPlayer::load(path);
    err = test::error_of([&] { p.next_frame(w, select); });
    CHECK(err.find(path + ": event 1: 'L1:1' is not a candidate") == 0);

    auto load_error = [&](const std::string& text) {
        test::write_file(path, text);
        return test::error_of([&] { ScriptPlayer::load(path); });
    };
    CHECK(load_error("{").find(path + ": not valid JSON") == 0);
    CHECK(load_error(R"({"click": "x"})").find("a JSON list of events") != std::string::npos);
    CHECK(load_error(R"([{"press": "x"}])").find(path + ": event 1: unknown event 'press'") == 0);
    CHECK(load_error(R"([{"key": "Hyper"}])").find(path + ": event 1: unknown key 'Hyper'") == 0);
    CHECK(load_error(R"([{"wait": -1}])").find("'wait' must be a number of frames") != std::string::npos);
    CHECK(load_error(R"([{"click": 3}])").find("'click' must be a string") != std::string::npos);
}
