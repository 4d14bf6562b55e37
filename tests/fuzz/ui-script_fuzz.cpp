// libFuzzer target for the workbench's script files (ui/script.h, ScriptPlayer::load): the fuzzed
// bytes are a file given to `interp ui --script`. Any input must load or throw interp::Error; a
// loaded script then plays to its end over a frame with one widget and one candidate, each frame
// either giving input or throwing interp::Error for a missing target.
#include <cstddef>
#include <cstdint>

#include "fuzz-files.h"
#include "src/core/error.h"
#include "ui/script.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    const std::filesystem::path path = fuzz::temp_dir() / "script.json";
    fuzz::write_file(path, data, size);
    interp::ui::ScriptPlayer player;
    try {
        player = interp::ui::ScriptPlayer::load(path.string());
    } catch (const interp::Error&) {
        return 0;
    }
    interp::ui::WidgetMap widgets;
    widgets.record("Drop", {10, 10, 50, 30});
    widgets.begin_frame();
    const auto select = [](const std::string& neuron) { return neuron == "L9:117"; };
    try {
        // Waits are bounded by the frames they ask for; cap the replay so a huge wait stays quick.
        for (int frame = 0; !player.done() && frame < 4096; ++frame) player.next_frame(widgets, select);
    } catch (const interp::Error&) {
    }
    return 0;
}
