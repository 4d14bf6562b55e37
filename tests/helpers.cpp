#include "helpers.h"

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <random>
#include <sstream>
#include <sys/wait.h>
#include <unistd.h>

#include <doctest/doctest.h>
#include <nlohmann/json.hpp>
#include <stb_image.h>

#include "src/core/error.h"
#include "src/sim/scene.h"

namespace test {

TempDir::TempDir() {
    std::random_device rd;
    for (int attempt = 0; attempt < 100; ++attempt) {
        fs::path p = fs::temp_directory_path() / ("interp-test-" + std::to_string(rd()));
        if (fs::create_directory(p)) {
            path_ = p;
            return;
        }
    }
    throw std::runtime_error("cannot create a temporary folder");
}

TempDir::~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
}

std::string quote(const std::string& s) {
    std::string q = "'";
    for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
    return q + "'";
}

std::string read_file(const fs::path& path) {
    std::ifstream in(path, std::ios::binary);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
}

std::string content_of(const fs::path& path) {
    const std::string bytes = read_file(path);
    const std::string ext = path.extension().string();
    if (ext == ".json") {
        nlohmann::ordered_json j = nlohmann::ordered_json::parse(bytes);
        j.erase("provenance");
        if (j.contains("parts"))
            for (auto& part : j["parts"]) part.erase("provenance");
        return j.dump();
    }
    if (ext == ".safetensors" && bytes.size() >= 8) {
        uint64_t n = 0;
        std::memcpy(&n, bytes.data(), 8);
        nlohmann::ordered_json header = nlohmann::ordered_json::parse(bytes.substr(8, n));
        if (header.contains("__metadata__")) header["__metadata__"].erase("provenance");
        return header.dump() + bytes.substr(8 + n);
    }
    return bytes;
}

void write_file(const fs::path& path, const std::string& bytes) {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

RunResult run(const std::string& command) {
    TempDir dir;
    const fs::path out = dir / "stdout", err = dir / "stderr";
    const std::string line = command + " >" + quote(out.string()) + " 2>" + quote(err.string()) + " </dev/null";
    int status = std::system(line.c_str());
    RunResult r;
    r.status = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    r.out = read_file(out);
    r.err = read_file(err);
    return r;
}

RunResult run_interp(const std::string& args) { return run(quote(INTERP_BINARY) + " " + args); }

bool mpi_available() {
#ifdef INTERP_MPIEXEC
    return fs::exists(INTERP_MPIEXEC);
#else
    return false;
#endif
}

int interp_lines(const std::string& err) {
    std::istringstream in(err);
    int n = 0;
    for (std::string line; std::getline(in, line);) n += line.rfind("interp:", 0) == 0;
    return n;
}

std::string mpirun_command(int ranks) {
#ifdef INTERP_MPIEXEC
    return quote(INTERP_MPIEXEC) + " -n " + std::to_string(ranks) + " --oversubscribe" + (::geteuid() == 0 ? " --allow-run-as-root" : "");
#else
    (void)ranks;
    throw std::logic_error("mpirun_command: this build has no MPI (check mpi_available() first)");
#endif
}

RunResult run_interp_mpi(int ranks, const std::string& args) { return run(mpirun_command(ranks) + " " + quote(INTERP_BINARY) + " " + args); }

std::string safetensors_bytes(const std::string& header, const std::string& data) {
    std::string bytes(8, '\0');
    uint64_t n = header.size();
    for (int i = 0; i < 8; ++i) bytes[i] = static_cast<char>((n >> (8 * i)) & 0xff);
    return bytes + header + data;
}

interp::model::SynthParams small_params() {
    interp::model::SynthParams p;
    p.layers = 2;
    p.d_model = 32;
    p.d_ff = 64;
    p.n_heads = 4;
    p.vocab = 512;
    p.quiet = true;
    return p;
}

void synth(const fs::path& dir, const interp::model::SynthParams& params) { interp::model::synth_write(dir.string(), params, true); }

std::string synth_openvla(const fs::path& dir) {
    interp::model::SynthParams params = small_params();
    params.layout = interp::model::SynthLayout::openvla;
    const fs::path out = dir / "openvla";
    synth(out, params);
    return out.string();
}

std::string short_goal_suite(const fs::path& dir, int max_steps) {
    nlohmann::json suite = nlohmann::json::parse(read_file(INTERP_TESTS_DIR "/../src/sim/suites/goal.json"));
    suite["scene"] = interp::sim::sim_assets_dir() + "/goal.xml";
    suite["max_steps"] = max_steps;
    const fs::path file = dir / "short-goal.json";
    write_file(file, suite.dump());
    return file.string();
}

std::string error_of(const std::function<void()>& fn) {
    try {
        fn();
    } catch (const interp::Error& e) {
        return e.what();
    }
    return "";
}

nlohmann::json projection_oracle(const fs::path& cache, const fs::path& model) {
    const RunResult r = run(std::string(INTERP_PYTHON) + " " + quote(INTERP_TESTS_DIR "/interp/projection_oracle.py") + " " +
                            quote(cache.string()) + " " + quote(model.string()));
    REQUIRE_MESSAGE(r.status == 0, r.err);
    return nlohmann::json::parse(r.out);
}

nlohmann::json check_projection_against_oracle(const fs::path& cache, const fs::path& model, double sem_tolerance) {
    const nlohmann::json j = projection_oracle(cache, model);
    const nlohmann::json& worst = j.at("worst");
    CAPTURE(j.dump());
    CHECK(j.at("rows_checked").get<int64_t>() > 0);
    CHECK(worst.at("tie_gap").get<double>() <= 1e-6);
    CHECK(worst.at("prob_rel").get<double>() <= 1e-5);
    CHECK(worst.at("lse_rel").get<double>() <= 1e-5);
    CHECK(worst.at("sem_norm_rel").get<double>() <= 1e-4);
    CHECK(worst.at("sem_rel").get<double>() <= sem_tolerance);
    return j;
}

std::string usage_message(const std::string& err) {
    const std::string hint = " --help lists the options)\n";
    const size_t start = err.find(": "), open = err.rfind(" (interp");
    if (line_count(err) != 1 || err.rfind("interp", 0) != 0 || start == std::string::npos || open == std::string::npos ||
        open < start || !err.ends_with(hint) || err.substr(open + 2, err.size() - hint.size() - open - 2) != err.substr(0, start))
        return "";
    return err.substr(start + 2, open - start - 2) + "\n";
}

int line_count(const std::string& s) {
    int n = 0;
    for (size_t i = 0; i < s.size(); ++i)
        if (s[i] == '\n' || i + 1 == s.size()) ++n;
    return n;
}

double png_pixel_variance(const std::string& path, int& width, int& height) {
    int channels = 0;
    unsigned char* px = stbi_load(path.c_str(), &width, &height, &channels, 3);
    if (!px) return -1;
    double sum = 0, sum2 = 0;
    const size_t n = static_cast<size_t>(width) * height * 3;
    for (size_t i = 0; i < n; ++i) sum += px[i], sum2 += double(px[i]) * px[i];
    stbi_image_free(px);
    return sum2 / n - (sum / n) * (sum / n);
}

}  // namespace test
