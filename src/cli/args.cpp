#include "src/cli/args.h"

#include <charconv>
#include <filesystem>
#include <string_view>

#include <unistd.h>

#include "src/dist/cluster.h"

namespace interp::cli {

namespace {

// The whole of `text` as a decimal integer (an optional minus sign, no spaces), or nullopt.
std::optional<int64_t> integer_of(std::string_view text) {
    int64_t value = 0;
    const char* end = text.data() + text.size();
    auto [stop, error] = std::from_chars(text.data(), end, value);
    if (text.empty() || error != std::errc() || stop != end) return std::nullopt;
    return value;
}

}  // namespace

Size parse_size(const std::string& option, const std::string& text) {
    const size_t x = text.find('x');
    const auto width = integer_of(std::string_view(text).substr(0, x));
    const auto height = x == std::string::npos ? std::nullopt : integer_of(std::string_view(text).substr(x + 1));
    if (!width || !height || *width <= 0 || *height <= 0 || *width > 1 << 16 || *height > 1 << 16)
        usage_fail(option, "'", text, "' is not WIDTHxHEIGHT (positive integers, for example 320x240)");
    return {static_cast<int>(*width), static_cast<int>(*height)};
}

model::NeuronId parse_neuron(const std::string& option, const std::string& text) {
    const auto neuron = model::neuron_id_parse(text);
    if (!neuron) usage_fail(option, "'", text, "' is not LAYER:NEURON (for example 9:117 or L9:117)");
    return *neuron;
}

IndexRange parse_range(const std::string& option, const std::string& text) {
    const size_t dash = text.find('-');
    const auto first = integer_of(std::string_view(text).substr(0, dash));
    const auto last = dash == std::string::npos ? first : integer_of(std::string_view(text).substr(dash + 1));
    if (!first || !last || *first < 0 || *last < *first)
        usage_fail(option, "'", text, "' is not A-B (A <= B) or A, non-negative integers (for example 16-31)");
    return {*first, *last + 1};
}

std::vector<int64_t> parse_integers(const std::string& option, const std::string& text) {
    std::vector<int64_t> values;
    size_t start = 0;
    while (start < text.size()) {
        const size_t comma = std::min(text.find(',', start), text.size());
        const std::string item = text.substr(start, comma - start);
        const auto value = integer_of(item);
        if (!value) usage_fail(option, "'", item, "' is not an integer (give comma-separated integers, for example 1,306,4874)");
        values.push_back(*value);
        start = comma + 1;
    }
    return values;
}

namespace {

CLI::Validator number_above(double floor, bool floor_allowed, const char* what) {
    auto check = [=](std::string& value) -> std::string {
        double v = 0;
        try {
            size_t used = 0;
            v = std::stod(value, &used);
            if (used != value.size()) return cat("'", value, "' is not a number");
        } catch (const std::exception&) {
            return cat("'", value, "' is not a number");
        }
        return v > floor || (floor_allowed && v == floor) ? "" : cat(value, " is not ", what);
    };
    return CLI::Validator(check, "", what);
}

}  // namespace

CLI::Validator positive() { return number_above(0, false, "positive"); }
CLI::Validator non_negative() { return number_above(0, true, "0 or more"); }

CLI::Option* add_threads_option(CLI::App* cmd, int& threads, const std::string& what) {
    threads = 0;
    return cmd->add_option("--threads", threads, what + " (default: every core; the output does not depend on it)")->check(non_negative());
}

std::string output_problem(const std::string& value, Output kind) {
    namespace fs = std::filesystem;
    fs::path path = fs::path(value).lexically_normal();
    const bool slash = path.filename().empty();
    if (slash) path = path.parent_path();
    if (path.empty()) return "an empty path";
    if (kind == Output::file && slash) return cat("'", value, "' ends in a slash: give a file's path");
    if (path.filename() == "." || path.filename() == ".." || path == path.root_path())
        return cat("'", value, "' is the current folder or one above it: give a ", kind == Output::file ? "file" : "folder", " of its own");
    const fs::path folder = path.has_parent_path() ? path.parent_path() : fs::path(".");
    std::error_code ec;
    if (!fs::is_directory(folder, ec)) return cat("'", value, "': the folder ", folder.string(), " does not exist (create it first)");
    if (::access(folder.c_str(), W_OK) != 0) return cat("'", value, "': the folder ", folder.string(), " is not writable");
    if (kind == Output::file && fs::is_directory(path, ec)) return cat("'", value, "' is a folder: give a file's path");
    if (kind == Output::folder && fs::exists(path, ec) && !fs::is_directory(path, ec))
        return cat("'", value, "' is a file: give a folder's path");
    return "";
}

std::string output_problem_agreed(const std::string& value, Output kind) {
    return dist::broadcast(dist::is_root() ? output_problem(value, kind) : "");
}

CLI::Validator output_path(Output kind) {
    return CLI::Validator([kind](std::string& value) { return output_problem_agreed(value, kind); }, "", "output path");
}

}  // namespace interp::cli
