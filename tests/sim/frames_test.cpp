// Contact sheets and frame folders (`interp sim --frames`).
#include <doctest/doctest.h>

#include "helpers.h"
#include "src/core/error.h"
#include "src/sim/frames.h"

using namespace interp::sim;

namespace {

// A width x height frame of one grey level.
Image flat(int width, int height, uint8_t level) {
    Image im;
    im.width = width, im.height = height;
    im.rgb.assign(static_cast<size_t>(width) * height * 3, level);
    return im;
}

uint8_t pixel(const Image& im, int x, int y) { return im.rgb[(static_cast<size_t>(y) * im.width + x) * 3]; }

}  // namespace

TEST_CASE("sim.frames: a contact sheet tiles frames in rows with 4-pixel white gaps") {
    const Image sheet = contact_sheet({flat(16, 12, 10), flat(16, 12, 20), flat(16, 12, 30)}, 2);
    CHECK(sheet.width == 2 * 16 + 3 * 4);
    CHECK(sheet.height == 2 * 12 + 3 * 4);
    CHECK(pixel(sheet, 0, 0) == 255);
    CHECK(pixel(sheet, 4, 4) == 10);
    CHECK(pixel(sheet, 4 + 16 + 4, 4) == 20);
    CHECK(pixel(sheet, 4, 4 + 12 + 4) == 30);
    CHECK(pixel(sheet, 4 + 16 + 4, 4 + 12 + 4) == 255);  // no fourth frame
}

TEST_CASE("sim.frames: an episode's contact sheet keeps at most 24 tiles, every k-th frame and the last") {
    std::vector<Image> frames;
    for (int i = 0; i < 50; ++i) frames.push_back(flat(8, 6, static_cast<uint8_t>(i)));
    // Stride 3: frames 0, 3, ..., 48, then 49: 18 tiles in 3 rows of 6.
    const Image sheet = episode_contact_sheet(frames);
    CHECK(sheet.width == 6 * 8 + 7 * 4);
    CHECK(sheet.height == 3 * 6 + 4 * 4);
    CHECK(pixel(sheet, 4 + 1 * 12, 4) == 3);
    CHECK(pixel(sheet, 4 + 4 * 12, 4 + 2 * 10) == 48);
    CHECK(pixel(sheet, 4 + 5 * 12, 4 + 2 * 10) == 49);
    frames.resize(24);  // stride 1: every frame, 4 rows
    CHECK(episode_contact_sheet(frames).height == 4 * 6 + 5 * 4);
}

TEST_CASE("sim.frames: frames_write writes numbered PNGs and the contact sheet, or nothing") {
    test::TempDir dir;
    const std::vector<Image> frames = {flat(8, 6, 0), flat(8, 6, 100), flat(8, 6, 200)};
    frames_write((dir / "f").string(), frames);
    int w = 0, h = 0;
    CHECK(test::png_pixel_variance((dir / "f" / "frame_0002.png").string(), w, h) == 0);
    CHECK(w == 8);
    CHECK(h == 6);
    CHECK(test::png_pixel_variance((dir / "f" / "contact_sheet.png").string(), w, h) > 0);
    CHECK(w == 3 * 8 + 4 * 4);
    int files = 0;
    for (const auto& e : test::fs::directory_iterator(dir / "f")) files += e.is_regular_file();
    CHECK(files == 4);
    test::write_file(dir / "file", "not a folder");
    CHECK(test::error_of([&] { frames_write((dir / "file" / "f").string(), frames); }).find("file") != std::string::npos);
    CHECK(test::read_file(dir / "file") == "not a folder");
}
