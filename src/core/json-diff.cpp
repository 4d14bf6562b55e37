#include "src/core/json-diff.h"

namespace interp::inline core {

namespace {

std::string shown(const nlohmann::ordered_json& v) {
    const std::string text = v.dump();
    return text.size() <= 80 ? text : text.substr(0, 77) + "...";
}

std::string named(const std::string& at) { return at.empty() ? "the document" : at; }

}  // namespace

std::string json_first_difference(const nlohmann::ordered_json& recorded, const nlohmann::ordered_json& now, const std::string& at) {
    if (recorded == now) return "";
    if (recorded.is_object() && now.is_object()) {
        for (const auto& [key, value] : recorded.items()) {
            const std::string path = at.empty() ? key : at + "." + key;
            const auto it = now.find(key);
            if (it == now.end()) return path + ": missing now";
            if (std::string d = json_first_difference(value, *it, path); !d.empty()) return d;
        }
        for (const auto& [key, value] : now.items())
            if (!recorded.contains(key)) return (at.empty() ? key : at + "." + key) + ": not recorded";
    }
    if (recorded.is_array() && now.is_array()) {
        const size_t n = std::min(recorded.size(), now.size());
        for (size_t i = 0; i < n; ++i)
            if (std::string d = json_first_difference(recorded[i], now[i], at + "[" + std::to_string(i) + "]"); !d.empty()) return d;
        return named(at) + ": " + std::to_string(recorded.size()) + " entries recorded, " + std::to_string(now.size()) + " now";
    }
    return named(at) + ": " + shown(recorded) + " recorded, " + shown(now) + " now";
}

}  // namespace interp::core
