// The one parser of neuron names "LAYER:NEURON".
#include <doctest/doctest.h>

#include "src/model/neuron-id.h"

using interp::model::NeuronId;
using interp::model::neuron_id_parse;

TEST_CASE("neuron id: LAYER:NEURON with an optional L, non-negative integers and nothing else") {
    CHECK(neuron_id_parse("9:117") == NeuronId{9, 117});
    CHECK(neuron_id_parse("L9:117") == NeuronId{9, 117});
    CHECK(neuron_id_parse("l0:0") == NeuronId{0, 0});
    CHECK(neuron_id_parse("31:11007") == NeuronId{31, 11007});
    for (const char* bad : {"", "9", "9:", ":117", "L", "L:1", "9:117x", " 9:117", "9: 117", "-1:3", "9:-3", "+9:117",
                            "9:1:2", "LL9:117", "9.0:117", "99999999999999999999:1"}) {
        CAPTURE(bad);
        CHECK_FALSE(neuron_id_parse(bad).has_value());
    }
}
