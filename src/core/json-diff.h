// Where two JSON documents first differ, for saying why a result did not come out the same.
#pragma once

#include <string>

#include <nlohmann/json.hpp>

namespace interp::inline core {

// The first place, in document order, where `now` differs from `recorded`, as the path to it and
// both values: "trace.height_m[37]: 0.1234 recorded, 0.1241 now" ("" when they are equal). Keys
// only one side has count as differences ("metrics.sat: missing now").
std::string json_first_difference(const nlohmann::ordered_json& recorded, const nlohmann::ordered_json& now, const std::string& at = "");

}  // namespace interp::core
