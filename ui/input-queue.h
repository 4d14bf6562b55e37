// The workbench's input queue. Dear ImGui 1.86 reads input as state once a frame (io.KeysDown,
// io.MouseDown) and has no queue of its own (that came in 1.87): a key pressed and released
// between two frames was never seen down, so the press did nothing. Every input source — the
// GLFW window's callbacks, the script player, tests — records events here in the order they
// happened, and the backend's begin_frame applies them to ImGuiIO, at most one transition of each
// key and button a frame: a press and its release in one frame become a press this frame and a
// release the next, so that every press acts exactly once however short it was.
//
// Keys are GLFW key codes, as everywhere in the workbench (ui/backend.h); the modifier flags
// (io.KeyCtrl, ...) follow the modifier keys (key::left_control, ...) as they are applied, so a
// shortcut sees the modifiers that were down when its key went down. No GLFW or ImGui here (the
// script player and its fuzz target use it without either): input_apply (ui/backend.h) copies a
// frame's InputState into ImGuiIO.
#pragma once

#include <bitset>
#include <cfloat>
#include <cstddef>
#include <deque>
#include <string>
#include <vector>

namespace interp::ui {

constexpr int kInputKeys = 512;   // io.KeysDown's size; GLFW's codes end at 348
constexpr int kInputButtons = 5;  // io.MouseDown's size: left, right, middle and two extras

// The input ImGui is given for one frame.
struct InputState {
    std::bitset<kInputKeys> keys;  // down, by GLFW key code
    bool ctrl = false, shift = false, alt = false, super = false;
    std::bitset<kInputButtons> buttons;
    float mouse_x = -FLT_MAX, mouse_y = -FLT_MAX;  // -FLT_MAX: no mouse (ImGui's convention)
    float wheel_x = 0, wheel_y = 0;                // scrolled this frame
    std::vector<unsigned int> characters;          // typed this frame
    size_t events = 0;                             // queued events this frame took
};

class InputQueue {
public:
    static constexpr int kKeys = kInputKeys, kButtons = kInputButtons;

    // Recording. A key or button event that would not change its state (as queued so far) is
    // dropped: GLFW's auto-repeat, a release the window never saw pressed. Codes out of range too.
    void key(int code, bool down);
    void character(unsigned int codepoint);
    void text(const std::string& utf8);  // characters typed; invalid UTF-8 bytes become U+FFFD
    void mouse_pos(float x, float y);
    void mouse_gone();                   // the pointer left the window (ImGui's "no mouse")
    void mouse_button(int button, bool down);
    void scroll(float dx, float dy);
    // Brings the modifier keys to the state a key event reports (GLFW's mods): presses the left
    // key of a modifier that is down but was never seen going down (held while another window
    // had the keyboard), releases both keys of one that is up. Call before that key's event.
    void modifiers(bool ctrl, bool shift, bool alt, bool super);

    // Once a frame, before ImGui::NewFrame: takes queued events in order and stops before the
    // first that would be a second transition of a key or button in this frame, a modifier key
    // changing after another key's press, or a mouse move after a button's change; the rest waits
    // for the next frame. Returns the frame's input: the whole state (keys, modifiers, buttons,
    // position), and what was scrolled and typed in this frame alone.
    const InputState& next_frame();

    bool empty() const { return events_.empty(); }
    size_t pending() const { return events_.size(); }
    // The last next_frame()'s state; and a key's or button's once everything queued is taken.
    const InputState& state() const { return state_; }
    bool key_queued_down(int code) const { return code >= 0 && code < kKeys && queued_keys_[code]; }
    bool button_queued_down(int button) const { return button >= 0 && button < kButtons && queued_buttons_[button]; }

private:
    struct Event {
        enum class Kind { key, character, mouse_pos, mouse_button, scroll } kind = Kind::key;
        int code = 0;  // key code, button, or character's codepoint
        bool down = false;
        float x = 0, y = 0;
    };

    std::deque<Event> events_;
    InputState state_;
    std::bitset<kKeys> queued_keys_;
    std::bitset<kButtons> queued_buttons_;
    float queued_mouse_x_ = -FLT_MAX, queued_mouse_y_ = -FLT_MAX;
};

}  // namespace interp::ui
