// libFuzzer target for the workbench's session reader (ui/state.h, State::session_load) over a
// fixed list of candidates. Whatever the bytes, loading must either throw interp::Error or leave a
// state whose session saves and loads back to the same session; any other exception, a crash or
// undefined behaviour fails.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>

#include "src/core/error.h"
#include "src/core/json-file.h"
#include "ui/state.h"

namespace {

interp::Candidates candidates() {
    interp::Candidates c;
    c.model.fingerprint = "fp:a";
    const int64_t neurons[][2] = {{9, 117}, {4, 3}, {12, 610}, {0, 0}};
    for (const auto& [layer, index] : neurons) {
        interp::Neuron n;
        n.layer = layer, n.index = index, n.cosine = 0.5f;
        n.top_tokens.push_back({7, "\xe2\x96\x81up", 0.5f, true});
        c.neurons.push_back(n);
    }
    return c;
}

// A folder of this process's own for the session files, removed at exit.
struct TempFolder {
    std::filesystem::path dir = std::filesystem::temp_directory_path() / ("interp-ui-session-fuzz-" + std::to_string(getpid()));
    TempFolder() { std::filesystem::create_directories(dir); }
    ~TempFolder() { std::filesystem::remove_all(dir); }
    std::string file(const char* name) const { return (dir / name).string(); }
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    static const interp::Candidates fixed = candidates();
    static const TempFolder temp;
    const std::string first = temp.file("loaded.json"), second = temp.file("saved.json");
    std::ofstream(first, std::ios::binary).write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
    interp::ui::State s;
    s.set_candidates(fixed, "c.json");
    try {
        s.session_load(first);
    } catch (const interp::Error&) {
        return 0;
    }
    const nlohmann::ordered_json saved = s.session_json();
    interp::json_write_file(second, saved);
    interp::ui::State t;
    t.set_candidates(fixed, "c.json");
    t.session_load(second);  // what was saved must load (an Error here escapes and fails the run)
    if (t.session_json() != saved) __builtin_trap();
    return 0;
}
