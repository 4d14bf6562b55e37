// Contact sheets and frame folders.
#include "src/sim/frames.h"

#include <algorithm>
#include <cstdio>
#include <cstring>

#include "src/core/atomic-file.h"
#include "src/core/png.h"

namespace interp::sim {

Image contact_sheet(const std::vector<Image>& frames, int columns) {
    Image sheet;
    if (frames.empty()) return sheet;
    int w = frames[0].width, h = frames[0].height, gap = 4;
    columns = std::max(1, std::min<int>(columns, static_cast<int>(frames.size())));
    int rows = (static_cast<int>(frames.size()) + columns - 1) / columns;
    sheet.width = columns * w + (columns + 1) * gap;
    sheet.height = rows * h + (rows + 1) * gap;
    sheet.rgb.assign(static_cast<size_t>(sheet.width) * sheet.height * 3, 255);
    for (size_t i = 0; i < frames.size(); ++i) {
        int x0 = gap + static_cast<int>(i % columns) * (w + gap), y0 = gap + static_cast<int>(i / columns) * (h + gap);
        for (int y = 0; y < h; ++y)
            std::memcpy(&sheet.rgb[(static_cast<size_t>(y0 + y) * sheet.width + x0) * 3], &frames[i].rgb[static_cast<size_t>(y) * w * 3], w * 3);
    }
    return sheet;
}

Image episode_contact_sheet(const std::vector<Image>& frames) {
    constexpr size_t kMaxTiles = 24;
    constexpr int kColumns = 6;
    if (frames.empty()) return {};
    std::vector<Image> tiles;
    const size_t stride = (frames.size() + kMaxTiles - 1) / kMaxTiles;
    for (size_t i = 0; i < frames.size(); i += stride) tiles.push_back(frames[i]);
    if ((frames.size() - 1) % stride) tiles.push_back(frames.back());
    return contact_sheet(tiles, kColumns);
}

void frames_write(const std::string& folder, const std::vector<Image>& frames) {
    AtomicFolder out(folder);
    for (size_t i = 0; i < frames.size(); ++i) {
        char name[32];
        std::snprintf(name, sizeof name, "/frame_%04zu.png", i);
        png_write(out.path() + name, frames[i].width, frames[i].height, frames[i].rgb);
    }
    if (!frames.empty()) {
        const Image sheet = episode_contact_sheet(frames);
        png_write(out.path() + "/contact_sheet.png", sheet.width, sheet.height, sheet.rgb);
    }
    out.commit();
}

}  // namespace interp::sim
