#include "ui/input-queue.h"

#include "ui/backend.h"

namespace interp::ui {

namespace {

bool is_modifier(int code) { return code >= key::left_shift && code <= key::right_super; }

}  // namespace

void InputQueue::key(int code, bool down) {
    if (code < 0 || code >= kKeys || queued_keys_[code] == down) return;
    queued_keys_[code] = down;
    events_.push_back({Event::Kind::key, code, down});
}

void InputQueue::character(unsigned int codepoint) {
    if (codepoint == 0) return;  // ImGui ignores it too
    events_.push_back({Event::Kind::character, static_cast<int>(codepoint)});
}

void InputQueue::text(const std::string& utf8) {
    for (size_t i = 0; i < utf8.size();) {
        const auto c = static_cast<unsigned char>(utf8[i]);
        const size_t extra = c < 0x80 ? 0 : (c & 0xE0) == 0xC0 ? 1 : (c & 0xF0) == 0xE0 ? 2 : (c & 0xF8) == 0xF0 ? 3 : 4;
        unsigned int cp = extra == 0 ? c : extra == 1 ? c & 0x1Fu : extra == 2 ? c & 0x0Fu : c & 0x07u;
        bool ok = extra < 4 && i + extra < utf8.size();
        for (size_t k = 1; ok && k <= extra; ++k) {
            const auto b = static_cast<unsigned char>(utf8[i + k]);
            ok = (b & 0xC0) == 0x80;
            cp = cp << 6 | (b & 0x3Fu);
        }
        character(ok ? cp : 0xFFFD);
        i += ok ? extra + 1 : 1;  // a bad lead or continuation byte costs one byte, not the rest
    }
}

void InputQueue::mouse_pos(float x, float y) {
    if (x == queued_mouse_x_ && y == queued_mouse_y_) return;
    queued_mouse_x_ = x, queued_mouse_y_ = y;
    events_.push_back({Event::Kind::mouse_pos, 0, false, x, y});
}

void InputQueue::mouse_gone() { mouse_pos(-FLT_MAX, -FLT_MAX); }

void InputQueue::mouse_button(int button, bool down) {
    if (button < 0 || button >= kButtons || queued_buttons_[button] == down) return;
    queued_buttons_[button] = down;
    events_.push_back({Event::Kind::mouse_button, button, down});
}

void InputQueue::scroll(float dx, float dy) {
    if (dx != 0 || dy != 0) events_.push_back({Event::Kind::scroll, 0, false, dx, dy});
}

void InputQueue::modifiers(bool ctrl, bool shift, bool alt, bool super) {
    const struct {
        bool down;
        int left, right;
    } mods[] = {{ctrl, key::left_control, key::right_control}, {shift, key::left_shift, key::right_shift},
                {alt, key::left_alt, key::right_alt}, {super, key::left_super, key::right_super}};
    for (const auto& m : mods) {
        const bool queued = queued_keys_[m.left] || queued_keys_[m.right];
        if (m.down && !queued) key(m.left, true);
        if (!m.down && queued) key(m.left, false), key(m.right, false);
    }
}

const InputState& InputQueue::next_frame() {
    InputState& s = state_;
    s.wheel_x = s.wheel_y = 0;
    s.characters.clear();
    s.events = 0;
    std::bitset<kKeys> keys_changed;
    std::bitset<kButtons> buttons_changed;
    bool key_pressed = false, button_changed = false;  // this frame: a non-modifier key went down, any button changed
    for (; !events_.empty(); events_.pop_front(), ++s.events) {
        const Event& e = events_.front();
        if (e.kind == Event::Kind::key) {
            // ImGui sees one state a frame: a second transition would undo the first unseen.
            if (keys_changed[e.code]) break;
            // A key's press reads the modifiers when the frame starts: a modifier changing after
            // it waits, or Ctrl pressed just after E would turn E into Ctrl+E.
            const bool modifier = is_modifier(e.code);
            if (modifier && key_pressed) break;
            keys_changed[e.code] = true;
            s.keys[e.code] = e.down;
            key_pressed = key_pressed || (!modifier && e.down);
        } else if (e.kind == Event::Kind::mouse_button) {
            if (buttons_changed[e.code]) break;
            buttons_changed[e.code] = true, button_changed = true;
            s.buttons[e.code] = e.down;
        } else if (e.kind == Event::Kind::mouse_pos) {
            // ImGui takes a click where the mouse is in the frame the button changes (MouseClickedPos,
            // the hovered widget on release): a move after it waits for the next frame.
            if (button_changed) break;
            s.mouse_x = e.x, s.mouse_y = e.y;
        } else if (e.kind == Event::Kind::character) {
            s.characters.push_back(static_cast<unsigned int>(e.code));
        } else {
            s.wheel_x += e.x;
            s.wheel_y += e.y;
        }
    }
    s.ctrl = s.keys[key::left_control] || s.keys[key::right_control];
    s.shift = s.keys[key::left_shift] || s.keys[key::right_shift];
    s.alt = s.keys[key::left_alt] || s.keys[key::right_alt];
    s.super = s.keys[key::left_super] || s.keys[key::right_super];
    return s;
}

}  // namespace interp::ui
