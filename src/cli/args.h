// Command-line values that several subcommands take, each parsed by one rule. A malformed value is
// bad usage: these throw CLI::ValidationError ("--size: '12' is not WIDTHxHEIGHT ..."), which
// main() reports as CLI11 reports its own usage errors, with exit status 2 (1 is for bad input).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "src/core/error.h"
#include "src/core/threads.h"
#include "src/model/neuron-id.h"

namespace interp::cli {

// Throws the usage error "OPTION: MESSAGE" (exit status 2).
template <typename... Args>
[[noreturn]] void usage_fail(const std::string& option, Args&&... message) {
    throw CLI::ValidationError(option, cat(std::forward<Args>(message)...));
}

struct Size {
    int width = 0, height = 0;
};
// "WIDTHxHEIGHT", two positive integers: "320x240".
Size parse_size(const std::string& option, const std::string& text);

// "LAYER:NEURON", optionally after an L: "9:117" or "L9:117" (model/neuron-id.h).
model::NeuronId parse_neuron(const std::string& option, const std::string& text);

// An inclusive range "A-B" or a single "A" of non-negative integers, as [begin, end): layers
// (--layers 16-31), seeds.
struct IndexRange {
    int64_t begin = 0, end = 0;
};
IndexRange parse_range(const std::string& option, const std::string& text);

// Comma-separated integers: "1,306,4874" (token ids).
std::vector<int64_t> parse_integers(const std::string& option, const std::string& text);

// Numbers that must be above 0, or at least 0: "--threads: 0 is not positive" (CLI11's own checks
// print the whole range of a double).
CLI::Validator positive();
CLI::Validator non_negative();

// The --threads of a command whose output does not depend on it: `what` ("Episodes run side by
// side") on that many threads, 0 for every core this process may use (core::available_cores():
// its affinity, or a rank's share of its host). Sets `threads` to 0, the default; the command
// turns 0 into that count with thread_count() before it runs, or hands it to code that does.
CLI::Option* add_threads_option(CLI::App* cmd, int& threads, const std::string& what);

// A path a command writes: a file, a folder it makes whole, or either (eval's --out is a folder
// with --paper-table, which eval checks again once it knows). Its folder must exist and be
// writable; a file's path must not be a folder or end in a slash, nor a folder's be a file, and
// neither may be the current folder or one above it. Checked as the command line is read, so that
// a job of hours cannot end on an output it is unable to write. "report/" names the folder
// report. output_problem says what is wrong ("" when nothing); under MPI, output_problem_agreed
// (and so output_path) checks on rank 0, which writes, and gives every rank its verdict, so that
// all stop alike. Every rank must call it, in the same order.
enum class Output { file, folder, either };
std::string output_problem(const std::string& value, Output kind);
std::string output_problem_agreed(const std::string& value, Output kind);
CLI::Validator output_path(Output kind);

}  // namespace interp::cli
