// Shared pieces of the tests: temporary folders, running the interp binary, hand-assembled
// safetensors bytes, and small synthetic checkpoints.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <source_location>
#include <string>

#include <nlohmann/json.hpp>

#include "src/model/synth.h"

namespace test {

namespace fs = std::filesystem;

// A fresh folder under the system temp dir, removed with its contents at scope exit.
class TempDir {
public:
    TempDir();
    ~TempDir();
    TempDir(const TempDir&) = delete;
    TempDir& operator=(const TempDir&) = delete;
    const fs::path& path() const { return path_; }
    fs::path operator/(const std::string& name) const { return path_ / name; }

private:
    fs::path path_;
};

struct RunResult {
    int status = -1;  // exit status, or 128 + signal
    std::string out, err;
};

// Runs a shell command line, capturing stdout and stderr.
RunResult run(const std::string& command);
// Runs the interp binary built beside the tests with the given (shell-quoted) arguments.
RunResult run_interp(const std::string& args);
// Whether this build has MPI and its mpirun (tests that need them skip without).
bool mpi_available();
// The mpirun command line that starts `ranks` processes: oversubscribed (more ranks than cores is
// fine for a test) and, when the tests run as root (as CI does), allowed to.
std::string mpirun_command(int ranks);
// Runs the interp binary as `ranks` ranks under mpirun_command.
RunResult run_interp_mpi(int ranks, const std::string& args);
// The lines of a run's stderr that interp wrote, starting "interp:" (under mpirun, the launcher
// adds banners of its own).
int interp_lines(const std::string& err);
// Single-quotes a string for /bin/sh.
std::string quote(const std::string& s);

std::string read_file(const fs::path& path);
void write_file(const fs::path& path, const std::string& bytes);
// A file's bytes without its provenance (src/core/provenance.h), which says how and when it was
// made: what "the same output" means across thread counts, ranks and resumed jobs. A JSON file
// loses its "provenance" (and its parts' provenance), a safetensors file that metadata key;
// other files are returned whole.
std::string content_of(const fs::path& path);

// The bytes of a safetensors file: 8-byte little-endian length, the header text as given, data.
std::string safetensors_bytes(const std::string& header, const std::string& data);

// Small synthetic checkpoints for tests: 2 layers, d_model 32, d_ff 64, 4 heads, 512 pieces.
interp::model::SynthParams small_params();
void synth(const fs::path& dir, const interp::model::SynthParams& params);
// small_params() in OpenVLA's layout (towers, projector, action tokens, norm_stats), written as
// DIR/openvla; returns that folder.
std::string synth_openvla(const fs::path& dir);

// goal's scene and tasks with episodes of `max_steps` steps, written as a suite file in `dir`;
// returns its path. An OpenVLA episode of 24 steps is LIBERO's 10 wait steps and 14 acted.
std::string short_goal_suite(const fs::path& dir, int max_steps);

// The message of the interp::Error that fn throws, or "" when it throws none.
std::string error_of(const std::function<void()>& fn);

// Decodes a PNG (as RGB) and returns the variance of its pixel values: 0 for a blank image, -1
// when the file is not a readable PNG. Sets its width and height.
double png_pixel_variance(const std::string& path, int& width, int& height);

// Runs the independent numpy oracle (interp/projection_oracle.py) on a projection cache and the
// model it was computed from, and checks the cache within the tolerances it promises: top-k ids
// equal except between probabilities within 1e-6 of each other, probabilities within 1e-5
// relative, log-sum-exp within 1e-5 relative (at least 1 absolute), |sem| within 1e-4 relative, and
// stored sem within `sem_tolerance` relative (f32 1e-4; f16 storage rounds to 2^-11). Returns the
// oracle's report (metadata, shapes, the planted neurons' top tokens). projection_oracle runs it
// without checking.
nlohmann::json projection_oracle(const fs::path& cache, const fs::path& model);
nlohmann::json check_projection_against_oracle(const fs::path& cache, const fs::path& model, double sem_tolerance = 1e-4);

// Marks the running test case as skipped, for a missing tool or CPU feature, and logs why; the
// caller returns at once (`return test::skip("...")`). When every test case of a run skipped and
// none failed, interp_tests exits with kSkipExitCode, which CTest reports as skipped (main.cpp).
constexpr int kSkipExitCode = 77;
void skip(const std::string& reason, std::source_location where = std::source_location::current());

// Number of lines in a string (a trailing newline does not start a new one).
int line_count(const std::string& s);

// A usage error's message as the option parser gave it, with a newline: "--size: '12' is not ...\n"
// out of "interp ui: --size: '12' is not ... (interp ui --help lists the options)\n"; "" for a
// stderr that is not one usage error's line.
std::string usage_message(const std::string& err);

}  // namespace test
