// Drawing helpers the workbench's panels share (ImGui): its colours, text in the monospaced font,
// and recording a widget's rectangle for scripted clicks.
#pragma once

#include <string>

#include <imgui.h>

#include "ui/script.h"

namespace interp::ui {

inline const ImVec4 kKeep(0.40f, 0.82f, 0.47f, 1), kReject(0.94f, 0.40f, 0.40f, 1), kUndecided(0.64f, 0.66f, 0.70f, 1);
inline const ImVec4 kAccent(0.45f, 0.70f, 1.00f, 1), kMuted(0.55f, 0.57f, 0.62f, 1);

// Text in the monospaced font (token pieces: whitespace markers line up).
void text_mono(const std::string& s, const ImVec4* colour = nullptr);
float text_mono_width(const std::string& s);  // its width there, in pixels
// Records the last item's rectangle under `label`, when it is visible.
void track_item(WidgetMap& widgets, const std::string& label);
// A horizontal bar of `fraction` (0-1) of the available width less `right`, in `colour`.
void bar(float fraction, const ImVec4& colour, float right = 0);

}  // namespace interp::ui
