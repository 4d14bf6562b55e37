// Camera frames of an episode on disk: numbered PNGs and a contact sheet that shows the whole
// episode at a glance (`interp sim --frames`).
#pragma once

#include <string>
#include <vector>

#include "src/sim/camera.h"

namespace interp::sim {

// Tiles frames (all the same size) into one image, `columns` wide, on a white background.
Image contact_sheet(const std::vector<Image>& frames, int columns);

// The contact sheet of an episode: at most 24 tiles, six to a row, every k-th frame and the last.
Image episode_contact_sheet(const std::vector<Image>& frames);

// Writes frame_0000.png, frame_0001.png, ... and contact_sheet.png (episode_contact_sheet) into
// `folder`, which appears whole (replacing what was there) or not at all. Throws Error naming the
// file that cannot be written.
void frames_write(const std::string& folder, const std::vector<Image>& frames);

}  // namespace interp::sim
