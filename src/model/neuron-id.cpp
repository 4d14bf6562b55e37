#include "src/model/neuron-id.h"

#include <charconv>

namespace interp::model {

namespace {

// A whole non-negative decimal integer (no sign, no spaces, no overflow).
std::optional<int64_t> whole_number(std::string_view text) {
    int64_t value = 0;
    const char* end = text.data() + text.size();
    if (text.empty() || text[0] < '0' || text[0] > '9') return std::nullopt;
    auto [stop, error] = std::from_chars(text.data(), end, value);
    if (error != std::errc() || stop != end) return std::nullopt;
    return value;
}

}  // namespace

std::optional<NeuronId> neuron_id_parse(std::string_view text) {
    if (!text.empty() && (text[0] == 'L' || text[0] == 'l')) text.remove_prefix(1);
    const size_t colon = text.find(':');
    if (colon == std::string_view::npos) return std::nullopt;
    const auto layer = whole_number(text.substr(0, colon)), index = whole_number(text.substr(colon + 1));
    if (!layer || !index) return std::nullopt;
    return NeuronId{*layer, *index};
}

}  // namespace interp::model
