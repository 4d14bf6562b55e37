// Scripted input for the workbench, replayed frame by frame: the headless tests drive the same
// panels a person uses, through the same ImGui input (mouse position and buttons, keys, typed text).
//
// Script file: a JSON list of events, each an object with one key:
//   {"click": "Drop"}         move the mouse to the widget labelled "Drop" and click it (3 frames);
//                             labels are what the widget shows: buttons, list rows ("L9:117"),
//                             text fields ("Reason", "Filter", "Token", "Concept tokens"), tabs
//   {"select": "L9:117"}      select a candidate and scroll the list to it (1 frame)
//   {"type": "too many colours"}  type text into the focused field (2 frames)
//   {"key": "Enter"}          press and release a key (2 frames: both are queued in the first, and the
//                             input queue holds the release back to the second): a letter or digit, Enter, Escape,
//                             Tab, Backspace, Delete, Space, Up, Down, Left, Right, PageUp, PageDown,
//                             Home, End; with modifiers "Ctrl+E", "Shift+Tab"
//   {"wait": 2}               let frames pass
// A click waits up to 10 frames for its label to appear (the workbench draws its first widgets in
// the second frame, and a window's tabs a frame after the window), so a script needs no leading
// wait. A label still not on screen then, or a select of a neuron that is not a candidate, is an
// error naming the script file, the event and the label.
//
// The player has no ImGui include: it fills an InputFrame that input_queue records as events into
// the backend's InputQueue (ui/input-queue.h), the queue the window's own input goes through, and
// it reads widget rectangles from a WidgetMap that the panels fill as they draw.
#pragma once

#include <functional>
#include <string>
#include <unordered_map>
#include <vector>

#include "ui/input-queue.h"

namespace interp::ui {

struct Rect {
    float x0 = 0, y0 = 0, x1 = 0, y1 = 0;
};

// The rectangles of the labelled widgets drawn in a frame.
class WidgetMap {
public:
    void begin_frame();  // what was recorded becomes the previous frame's
    void record(const std::string& label, Rect r);
    // The widget's rectangle in the last complete frame, or nullptr.
    const Rect* find(const std::string& label) const;
    std::vector<std::string> labels() const;  // of the last complete frame, sorted

private:
    std::unordered_map<std::string, Rect> current_, previous_;
};

// Parses a key name ("Ctrl+E", "Enter", "d") into a GLFW key code and modifiers; false if unknown.
bool key_parse(const std::string& name, int& code, bool& ctrl, bool& shift);

struct ScriptEvent {
    enum class Kind { click, select, type, key, wait } kind = Kind::wait;
    std::string arg;   // label, neuron, text or key name
    int frames = 0;    // wait
    int code = 0;      // key
    bool ctrl = false, shift = false;
};

// Input for one frame.
struct InputFrame {
    bool mouse_set = false;
    float mouse_x = 0, mouse_y = 0;
    bool mouse_down = false;
    int key = 0;  // pressed this frame (0: none)
    bool ctrl = false, shift = false;
    std::string text;
};

// Records a scripted frame's input as the events a person's hands would make: the mouse moving,
// the left button changing, modifiers down, the key down and up again, modifiers up, the text's
// characters. The queue spreads them over frames (a press and its release never share one).
void input_queue(InputQueue& queue, const InputFrame& in);

class ScriptPlayer {
public:
    // Reads a script file; throws Error naming the file and the event at fault.
    static ScriptPlayer load(const std::string& path);
    ScriptPlayer() = default;
    ScriptPlayer(std::vector<ScriptEvent> events, std::string path) : events_(std::move(events)), path_(std::move(path)) {}

    // The input of the next frame. `select` selects a candidate by name and says whether it is one.
    // Throws Error naming the script, the event and the label when a target is missing.
    InputFrame next_frame(const WidgetMap& widgets, const std::function<bool(const std::string&)>& select);
    bool done() const { return at_ >= events_.size(); }
    size_t size() const { return events_.size(); }

private:
    std::vector<ScriptEvent> events_;
    std::string path_;
    size_t at_ = 0;    // current event
    int step_ = 0;     // frame within it
    int waited_ = 0;   // frames a click has waited for its label
    float mouse_x_ = -1, mouse_y_ = -1;
};

}  // namespace interp::ui
