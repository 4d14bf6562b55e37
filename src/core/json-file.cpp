#include "src/core/json-file.h"

#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "src/core/atomic-file.h"
#include "src/core/error.h"

namespace interp::inline core {

std::string read_text_file(const std::string& path) {
    // A folder opens as a stream that reads nothing, which would surface as a parse error.
    if (std::error_code ec; std::filesystem::is_directory(path, ec)) fail(path, ": a folder, not a file");
    std::ifstream in(path, std::ios::binary);
    if (!in) fail(path, ": cannot open: ", std::strerror(errno));
    std::stringstream buffer;
    buffer << in.rdbuf();
    return buffer.str();
}

namespace {

template <typename Json>
Json parse_named(const std::string& text, const std::string& path) {
    try {
        return Json::parse(text);
    } catch (const nlohmann::json::exception& e) {
        std::string what = e.what();
        auto pos = what.find("] ");
        fail(path, ": not valid JSON: ", pos == std::string::npos ? what : what.substr(pos + 2));
    }
}

}  // namespace

nlohmann::json json_parse(const std::string& text, const std::string& path) { return parse_named<nlohmann::json>(text, path); }

nlohmann::json json_read_file(const std::string& path) { return json_parse(read_text_file(path), path); }

nlohmann::ordered_json json_parse_ordered(const std::string& text, const std::string& path) {
    return parse_named<nlohmann::ordered_json>(text, path);
}

nlohmann::ordered_json json_read_file_ordered(const std::string& path) { return json_parse_ordered(read_text_file(path), path); }

std::string json_file_text(const nlohmann::ordered_json& value, int indent) { return value.dump(indent) + "\n"; }

void json_write_file(const std::string& path, const nlohmann::ordered_json& value, int indent) {
    write_file_atomic(path, json_file_text(value, indent));
}

namespace {

const nlohmann::json& field(const nlohmann::json& obj, const std::string& key, const std::string& where) {
    if (!obj.is_object()) fail(where, ": not a JSON object");
    auto it = obj.find(key);
    if (it == obj.end()) fail(where, ": '", key, "' is missing");
    return *it;
}

}  // namespace

int64_t json_get_int(const nlohmann::json& obj, const std::string& key, const std::string& where) {
    const auto& v = field(obj, key, where);
    if (!v.is_number_integer()) fail(where, ": '", key, "' must be an integer, not ", v.dump());
    return v.get<int64_t>();
}

double json_get_number(const nlohmann::json& obj, const std::string& key, const std::string& where) {
    const auto& v = field(obj, key, where);
    if (!v.is_number() || !std::isfinite(v.get<double>())) fail(where, ": '", key, "' must be a finite number, not ", v.dump());
    return v.get<double>();
}

double json_get_number(const nlohmann::json& obj, const std::string& key, const std::string& where, double lo, double hi) {
    const double x = json_get_number(obj, key, where);
    if (x < lo || x > hi) fail(where, ": '", key, "' must be a finite number in [", lo, ", ", hi, "], not ", field(obj, key, where).dump());
    return x;
}

std::string json_get_string(const nlohmann::json& obj, const std::string& key, const std::string& where) {
    const auto& v = field(obj, key, where);
    if (!v.is_string()) fail(where, ": '", key, "' must be a string, not ", v.dump());
    return v.get<std::string>();
}

bool json_get_bool(const nlohmann::json& obj, const std::string& key, const std::string& where) {
    const auto& v = field(obj, key, where);
    if (!v.is_boolean()) fail(where, ": '", key, "' must be true or false, not ", v.dump());
    return v.get<bool>();
}

}  // namespace interp::core
