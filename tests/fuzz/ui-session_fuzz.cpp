// libFuzzer target for workbench sessions (interp.ui_session/1): the fuzzed bytes are a session
// file restored over the candidates of fixtures/candidates.json, as `interp ui --session` does.
// Any input must restore or throw interp::Error; an accepted session must save again.
#include <cstddef>
#include <cstdint>

#include "core/error.h"
#include "core/json-file.h"
#include "fuzz-files.h"
#include "ui/state.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    static const nlohmann::json candidates = interp::json_read_file(INTERP_FUZZ_FIXTURES "/candidates.json");
    const std::filesystem::path path = fuzz::temp_dir() / "candidates.session.json";
    fuzz::write_file(path, data, size);
    interp::ui::State state;
    state.set_candidates(candidates, "candidates.json");
    try {
        state.session_load(path.string());
        (void)state.session_json().dump();
    } catch (const interp::Error&) {
    }
    return 0;
}
