// Running again what a discovery file records (interp reproduce): a projection cache's layers
// are projected again from the model it names and compared bit for bit; candidates are matched
// again from their cache, model, concept and parameters; a neuron set is filtered again from its
// candidates with the decisions it holds. Each is compared with the file without its provenance
// (src/core/provenance.h), which says how and when it was made and is not part of the result.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace interp {

struct ItemCheck {
    std::string item;        // "layer 3", "candidates", "set"
    std::string difference;  // "" when identical; else where it first differs
};

struct Reproduction {
    std::vector<std::string> inputs_changed;  // what the work ran with that is not what the file records
    std::vector<ItemCheck> items;
    bool identical() const;
};

struct CacheReproduceParams {
    std::string model;            // the checkpoint folder ("": the one the cache records)
    int64_t layer_begin = -1;     // layers to project again, [begin, end); -1: the cache's first layer alone
    int64_t layer_end = -1;
    int threads = 0;              // 0: every core
};

// Throws Error naming the file when it does not record what the work needs (an older cache
// without its model folder: give one).
Reproduction reproduce_cache(const std::string& path, const CacheReproduceParams& params);
Reproduction reproduce_candidates(const std::string& path, int threads);
Reproduction reproduce_set(const std::string& path);

}  // namespace interp
