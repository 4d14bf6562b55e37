// libFuzzer target for the candidates and neuron-set reader (interp/neuron-set.h). Whatever the
// bytes, reading must either throw interp::Error or give structs that write and read back equal
// (the round-trip the format promises); any other exception, a crash or undefined behaviour fails.
#include <cstddef>
#include <cstdint>
#include <string>

#include "interp/neuron-set.h"
#include "src/core/error.h"
#include "src/core/json-file.h"

namespace {

template <typename Read, typename Write>
void read_and_round_trip(const nlohmann::ordered_json& j, Read read, Write write) {
    try {
        const auto once = read(j, "fuzz.json");
        const auto twice = read(write(once), "fuzz.json");
        if (!(once == twice)) __builtin_trap();
    } catch (const interp::Error&) {
    }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    nlohmann::ordered_json j;
    try {
        j = interp::json_parse_ordered(std::string(reinterpret_cast<const char*>(data), size), "fuzz.json");
    } catch (const interp::Error&) {
        return 0;
    }
    read_and_round_trip(j, interp::candidates_from_json, interp::candidates_to_json);
    read_and_round_trip(j, interp::neuron_set_from_json, interp::neuron_set_to_json);
    return 0;
}
