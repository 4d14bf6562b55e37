// A synthetic model with planted motion neurons, projected: the shared fixture of the matching,
// filtering and workbench tests. 8 layers of 128 neurons; the six motion words planted once
// each (up@4:10, down@5:20, left@6:30, right@6:31, forward@7:40, backward@7:127), two
// polysemantic distractors (left+bowl@3:50, up+cube@5:60) and two unrelated neurons.
#pragma once

#include "helpers.h"
#include <doctest/doctest.h>

#include "src/model/synth.h"

namespace test {

// The fixture's shape: 8 layers of 128 x 128, 1024 pieces, bf16.
inline interp::model::SynthParams fixture_params() {
    interp::model::SynthParams p = small_params();
    p.layers = 8;
    p.d_model = 128;
    p.d_ff = 128;
    p.vocab = 1024;
    p.dtype = interp::DType::BF16;
    return p;
}

// A model with the six motion words planted once each, two polysemantic distractors (a motion
// word mixed with an unrelated one) and two neurons planted on unrelated words, projected.
struct MotionFixture {
    TempDir dir;
    fs::path model = dir / "m", cache = dir / "cache.safetensors";
    MotionFixture() {
        interp::model::SynthParams p = fixture_params();
        p.plants = interp::model::synth_parse_plants(
            "up@4:10,down@5:20,left@6:30,right@6:31,forward@7:40,backward@7:127,"  // the concept
            "left+bowl@3:50,up+cube@5:60,"                                            // polysemantic
            "cube@2:70,plate@1:80");                                                  // unrelated
        synth(model, p);
        auto r = run_interp("project " + quote(model.string()) + " --quiet --out " + quote(cache.string()));
        REQUIRE_MESSAGE(r.status == 0, r.err);
    }
};

}  // namespace test
