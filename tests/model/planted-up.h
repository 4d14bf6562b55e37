// The fixture of the hook and generation tests: a small synthetic checkpoint whose neuron 1:17 is
// planted on `up` (its value vector gives `up` a logit of log V + 10 on its own), and an engine.
#pragma once

#include "helpers.h"
#include "src/model/engine.h"

namespace test {

struct PlantedUp {
    TempDir dir;
    interp::model::Checkpoint ck;
    interp::model::Engine engine;
    int64_t up, vocab;  // the token id of `up`, the rows of lm_head

    PlantedUp() : ck(write(dir)), engine(ck), up(*ck.tokenizer().find_word("up")), vocab(ck.lm_head().rows()) {}

private:
    static std::string write(const TempDir& dir) {
        interp::model::SynthParams p = small_params();
        p.plants = interp::model::synth_parse_plants("up@1:17");
        synth(dir / "m", p);
        return (dir / "m").string();
    }
};

}  // namespace test
