#include "llamacpp/llamacpp.h"

#include <dlfcn.h>

#include <filesystem>
#include <mutex>

#include "helpers.h"

namespace test::llamacpp {

std::string libraries(std::string& why) {
    static std::once_flag once;
    static std::string dir, reason;
    std::call_once(once, [] {
        // Beside the test binary's build folder, shared by every run of this build.
        const std::string dest = (std::filesystem::path(INTERP_BINARY).parent_path() / "llamacpp").string();
        const RunResult r = run("bash " + quote(INTERP_TESTS_DIR "/llamacpp/fetch.sh") + " " + quote(dest));
        if (r.status != 0) {
            reason = r.err.empty() ? "tests/llamacpp/fetch.sh failed" : r.err;
            return;
        }
        dir = dest + "/bins/linux-x64";
    });
    why = reason;
    return dir;
}

const Ggml* ggml(std::string& why) {
    static std::once_flag once;
    static Ggml functions;
    static bool loaded = false;
    static std::string reason;
    std::call_once(once, [] {
        const std::string dir = libraries(reason);
        if (dir.empty()) return;
        void* lib = dlopen((dir + "/libggml-base.so").c_str(), RTLD_NOW | RTLD_LOCAL);
        if (!lib) {
            reason = dlerror();
            return;
        }
        bool all = true;
        const auto get = [&](auto& fn, const char* name) {
            fn = reinterpret_cast<std::remove_reference_t<decltype(fn)>>(dlsym(lib, name));
            all = all && fn;
            if (!fn) reason = std::string("libggml-base.so has no ") + name;
        };
        get(functions.dequantize_row_q8_0, "dequantize_row_q8_0");
        get(functions.dequantize_row_q4_K, "dequantize_row_q4_K");
        get(functions.dequantize_row_q6_K, "dequantize_row_q6_K");
        get(functions.quantize_row_q8_0_ref, "quantize_row_q8_0_ref");
        get(functions.quantize_row_q4_K_ref, "quantize_row_q4_K_ref");
        get(functions.quantize_row_q6_K_ref, "quantize_row_q6_K_ref");
        loaded = all;
    });
    why = reason;
    return loaded ? &functions : nullptr;
}

}  // namespace test::llamacpp
