#include "ui/script.h"

#include <algorithm>
#include <cctype>

#include "src/core/error.h"
#include "src/core/json-file.h"
#include "ui/backend.h"

namespace interp::ui {

void WidgetMap::begin_frame() {
    previous_.swap(current_);
    current_.clear();
}

void WidgetMap::record(const std::string& label, Rect r) { current_[label] = r; }

const Rect* WidgetMap::find(const std::string& label) const {
    auto it = previous_.find(label);
    return it == previous_.end() ? nullptr : &it->second;
}

std::vector<std::string> WidgetMap::labels() const {
    std::vector<std::string> out;
    for (const auto& [label, rect] : previous_) out.push_back(label);
    std::sort(out.begin(), out.end());
    return out;
}

bool key_parse(const std::string& name, int& code, bool& ctrl, bool& shift) {
    ctrl = shift = false;
    std::string rest = name;
    for (;;) {
        auto lower = rest;
        std::transform(lower.begin(), lower.end(), lower.begin(), [](unsigned char c) { return std::tolower(c); });
        if (lower.rfind("ctrl+", 0) == 0) ctrl = true, rest = rest.substr(5);
        else if (lower.rfind("shift+", 0) == 0) shift = true, rest = rest.substr(6);
        else break;
    }
    if (rest.size() == 1 && std::isalnum(static_cast<unsigned char>(rest[0]))) {
        code = std::toupper(static_cast<unsigned char>(rest[0]));
        return true;
    }
    static const std::pair<const char*, int> names[] = {
        {"enter", key::enter}, {"return", key::enter}, {"escape", key::escape}, {"esc", key::escape}, {"tab", key::tab},
        {"backspace", key::backspace}, {"delete", key::del}, {"insert", key::insert}, {"space", key::space},
        {"up", key::up}, {"down", key::down}, {"left", key::left}, {"right", key::right}, {"pageup", key::page_up},
        {"pagedown", key::page_down}, {"home", key::home}, {"end", key::end}};
    std::string lower = rest;
    std::transform(lower.begin(), lower.end(), lower.begin(), [](unsigned char c) { return std::tolower(c); });
    for (const auto& [n, c] : names)
        if (lower == n) {
            code = c;
            return true;
        }
    return false;
}

void input_queue(InputQueue& queue, const InputFrame& in) {
    if (in.mouse_set) queue.mouse_pos(in.mouse_x, in.mouse_y);
    queue.mouse_button(0, in.mouse_down);
    if (in.key) {
        if (in.ctrl) queue.key(key::left_control, true);
        if (in.shift) queue.key(key::left_shift, true);
        queue.key(in.key, true);
        queue.key(in.key, false);
        if (in.shift) queue.key(key::left_shift, false);
        if (in.ctrl) queue.key(key::left_control, false);
    }
    if (!in.text.empty()) queue.text(in.text);
}

ScriptPlayer ScriptPlayer::load(const std::string& path) {
    const nlohmann::json j = json_read_file(path);
    if (!j.is_array())
        fail(path, ": a script is a JSON list of events, e.g. [{\"select\": \"L9:117\"}, {\"click\": \"Drop\"}, "
                   "{\"type\": \"why\"}, {\"key\": \"Enter\"}, {\"wait\": 2}]");
    std::vector<ScriptEvent> events;
    for (size_t i = 0; i < j.size(); ++i) {
        const std::string where = cat(path, ": event ", i + 1);
        const auto& e = j[i];
        if (!e.is_object() || e.size() != 1) fail(where, ": must be an object with one key (click, select, type, key or wait)");
        const std::string kind = e.begin().key();
        const auto& value = e.begin().value();
        ScriptEvent ev;
        if (kind != "wait" && kind != "click" && kind != "select" && kind != "type" && kind != "key")
            fail(where, ": unknown event '", kind, "' (click, select, type, key or wait)");
        if (kind == "wait") {
            if (!value.is_number_integer() || value.get<int>() < 0) fail(where, ": 'wait' must be a number of frames (0 or more)");
            ev.kind = ScriptEvent::Kind::wait;
            ev.frames = value.get<int>();
        } else {
            if (!value.is_string()) fail(where, ": '", kind, "' must be a string");
            ev.arg = value.get<std::string>();
            if (kind == "click") ev.kind = ScriptEvent::Kind::click;
            else if (kind == "select") ev.kind = ScriptEvent::Kind::select;
            else if (kind == "type") ev.kind = ScriptEvent::Kind::type;
            else {
                ev.kind = ScriptEvent::Kind::key;
                if (!key_parse(ev.arg, ev.code, ev.ctrl, ev.shift)) fail(where, ": unknown key '", ev.arg, "'");
            }
        }
        events.push_back(std::move(ev));
    }
    return ScriptPlayer(std::move(events), path);
}

constexpr int kClickPatience = 10;  // frames a click waits for its label (ui/script.h)

InputFrame ScriptPlayer::next_frame(const WidgetMap& widgets, const std::function<bool(const std::string&)>& select) {
    InputFrame in;
    in.mouse_set = true;
    in.mouse_x = mouse_x_, in.mouse_y = mouse_y_;
    if (done()) return in;
    const ScriptEvent& e = events_[at_];
    const std::string where = cat(path_, ": event ", at_ + 1);
    int frames = 1;
    switch (e.kind) {
        case ScriptEvent::Kind::click: {
            frames = 3;  // move there, press, release: ImGui sees a hover, then a click
            if (step_ == 0) {
                const Rect* r = widgets.find(e.arg);
                if (!r && ++waited_ <= kClickPatience) return in;  // not drawn yet: this frame draws it
                if (!r) {
                    std::string known;
                    for (const auto& l : widgets.labels()) known += (known.empty() ? "" : ", ") + l;
                    fail(where, ": no widget labelled '", e.arg, "' on screen after ", kClickPatience, " frames (on screen: ",
                         known.empty() ? "nothing" : known, ")");
                }
                waited_ = 0;
                mouse_x_ = (r->x0 + r->x1) / 2, mouse_y_ = (r->y0 + r->y1) / 2;
            }
            in.mouse_x = mouse_x_, in.mouse_y = mouse_y_;
            in.mouse_down = step_ == 1;
            break;
        }
        case ScriptEvent::Kind::select:
            if (!select(e.arg)) fail(where, ": '", e.arg, "' is not a candidate (select takes a neuron such as \"L9:117\")");
            break;
        case ScriptEvent::Kind::type:
            frames = 2;  // a field focused by the previous event takes the keyboard a frame later
            if (step_ == 1) in.text = e.arg;
            break;
        case ScriptEvent::Kind::key:
            frames = 2;  // down, then up
            if (step_ == 0) in.key = e.code, in.ctrl = e.ctrl, in.shift = e.shift;
            break;
        case ScriptEvent::Kind::wait:
            frames = std::max(1, e.frames);
            break;
    }
    if (++step_ >= frames) ++at_, step_ = 0;
    return in;
}

}  // namespace interp::ui
