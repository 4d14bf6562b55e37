// How an output file was made: the `provenance` object every file interp writes carries (JSON
// files at the top, a projection cache in its metadata, a report in its footer), with one writer
// and one reader (docs/DESIGN.md, "Provenance").
//
//   {"interp": {"version", "commit", "tree": "clean"|"modified"|"unknown"},
//    "command": [argv...], "date": "2026-12-20T21:04:05Z",
//    "host": {"cpu", "features": ["avx2", ...], "threads", "cores", "ranks"},
//    "libraries": {"mujoco", "openblas", "openblas_core", "sentencepiece", "hnswlib", "eigen"},
//    "kernels": {"projection": "bf16", ...}, "renderer": "..."}
//
// The record describes this process (this_run()): the build fills in its version and commit,
// main() the command line, the cores it may use and the libraries' versions, a command its thread count, and the code
// that chooses a kernel or creates a renderer says which. It is fixed from the moment a process
// starts writing, so two files one process writes carry the same record.
//
// Provenance says how a result was made; it is not part of the result. A file's bytes without its
// provenance are what "the same output" means (for any --threads, any number of ranks, a resumed
// job), and fingerprints that name a file's contents leave it out.
#pragma once

#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace interp::inline core {

struct Provenance {
    std::string version, commit, tree = "unknown";  // of interp: the build's version, git commit, tree state
    std::vector<std::string> command;                // the command line, word by word
    std::string date;                                // when the process started, ISO 8601 UTC
    std::string cpu;                                 // cpu_name()
    std::vector<std::string> cpu_features;           // of those that choose kernels (avx2, avx512f, avx512_bf16)
    int threads = 0, ranks = 1;                      // threads: the command's --threads (0: it has none)
    int cores = 0;                                   // available_cores() on rank 0 (0: not recorded, older files)
    std::map<std::string, std::string> libraries;    // name -> version, for those that change numbers
    std::map<std::string, std::string> kernels;      // what -> the kernel chosen ("projection" -> "bf16")
    std::string renderer;                            // the OpenGL renderer of frames ("" if none were rendered)
    bool operator==(const Provenance&) const = default;
};

// The CPU as /proc/cpuinfo names it, with its family and model and, for AMD, the microarchitecture
// they stand for: "AMD EPYC (family 25 model 17: Zen 4)". Every benchmark figure names it.
std::string cpu_name();

// This process's record, with what the build, the CPU and the clock say already filled in.
// Setters run before the work does (single-threaded); writers read it.
Provenance& this_run();
void provenance_note_kernel(const std::string& what, const std::string& kernel);
void provenance_note_renderer(const std::string& renderer);

// The writer, and the reader: it takes the fields it knows and ignores the rest, so a file from
// an older or newer interp still reads; a file without the object gives an empty record.
nlohmann::ordered_json provenance_json(const Provenance& p);
Provenance provenance_from_json(const nlohmann::json& j);
// The object of a file's top-level JSON ("provenance"), or an empty record.
Provenance provenance_of(const nlohmann::json& file);
bool provenance_empty(const Provenance& p);

// Every field as a dotted name and its value as text ("kernels.engine" -> "bf16").
std::map<std::string, std::string> provenance_fields(const Provenance& p);

// The fields whose values differ, as dotted names ("interp.commit", "libraries.openblas_core",
// "host.threads") with both values; the date and the command line are left out (they differ
// whenever anything is run again).
struct ProvenanceDifference {
    std::string field, first, second;
};
std::vector<ProvenanceDifference> provenance_differences(const Provenance& a, const Provenance& b);

// The current time as ISO 8601 UTC ("2026-12-13T10:04:05Z"), as provenance and decisions record it.
std::string utc_now_iso8601();

// One line for a person: "interp 0.1.0 (ba00543, clean) on AMD EPYC 9B45, 2 threads on 2 cores, 2026-12-20".
std::string provenance_summary(const Provenance& p);

}  // namespace interp::core
