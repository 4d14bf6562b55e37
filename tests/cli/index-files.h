// The files `interp index build` writes beside a projection cache, read back for byte comparisons
// between builds (other thread counts, other numbers of MPI ranks).
#pragma once

#include <string>

#include <nlohmann/json.hpp>

#include "helpers.h"

namespace test {

struct IndexFiles {
    std::string graph, tokens;  // CACHE.index.hnsw and CACHE.index.tokens.safetensors, byte for byte
    nlohmann::json meta;        // CACHE.index.json without the two file names, which follow the cache's, and its provenance
};

inline IndexFiles index_files(const fs::path& cache) {
    const std::string prefix = cache.string() + ".index";
    IndexFiles f{read_file(prefix + ".hnsw"), read_file(prefix + ".tokens.safetensors"),
                 nlohmann::json::parse(read_file(prefix + ".json"))};
    f.meta.erase("graph_file");
    f.meta.erase("tokens_file");
    f.meta.erase("provenance");
    return f;
}

// A copy of a projection cache under another name, so that its index is built beside it afresh.
inline std::string cache_copy(const fs::path& cache, const std::string& name) {
    const fs::path copy = cache.parent_path() / name;
    fs::copy_file(cache, copy, fs::copy_options::overwrite_existing);
    return copy.string();
}

}  // namespace test
