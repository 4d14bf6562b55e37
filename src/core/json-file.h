// JSON files in and out, with errors that name the file and the field.
#pragma once

#include <string>

#include <nlohmann/json.hpp>

namespace interp::inline core {

// The whole of `path`; throws Error "path: cannot open: ...".
std::string read_text_file(const std::string& path);
// Reads and parses `path`; throws Error "path: not valid JSON: ..." or "path: cannot open: ...".
nlohmann::json json_read_file(const std::string& path);
// The same, keeping the objects' key order (files whose key order carries meaning); and the
// parse of text already in memory, with errors naming `path`.
nlohmann::ordered_json json_read_file_ordered(const std::string& path);
nlohmann::ordered_json json_parse_ordered(const std::string& text, const std::string& path);
nlohmann::json json_parse(const std::string& text, const std::string& path);

// Writes `value` pretty-printed (2-space indent, or `indent`; -1: on one line), with a trailing
// newline, atomically.
void json_write_file(const std::string& path, const nlohmann::ordered_json& value, int indent = 2);
// The bytes json_write_file writes.
std::string json_file_text(const nlohmann::ordered_json& value, int indent = 2);

// Field access that reports "path: 'key' is missing" or "path: 'key' must be an integer". Numbers
// must be finite (1e999 parses as infinity), and within [lo, hi] where a range is given.
// `where` names the file (and the object inside it, e.g. "config.json: text_config").
int64_t json_get_int(const nlohmann::json& obj, const std::string& key, const std::string& where);
double json_get_number(const nlohmann::json& obj, const std::string& key, const std::string& where);
double json_get_number(const nlohmann::json& obj, const std::string& key, const std::string& where, double lo, double hi);
std::string json_get_string(const nlohmann::json& obj, const std::string& key, const std::string& where);
bool json_get_bool(const nlohmann::json& obj, const std::string& key, const std::string& where);

}  // namespace interp::core
