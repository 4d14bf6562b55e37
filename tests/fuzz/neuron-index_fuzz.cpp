// libFuzzer target for the neuron index's files (embeddings/neuron-index.h, NeuronIndex::load): a
// tiny index is built and saved once per process; each input replaces one of its files. First
// byte 'j': the rest is PREFIX.json, the metadata. Otherwise the rest is PREFIX.hnsw, hnswlib's
// graph, and the metadata records that file's hash, as a hand-copied or forged file would match
// it, so the bytes reach the graph reader. Any input must load or throw interp::Error; a loaded
// index answers a query.
#include <cstddef>
#include <cstdint>
#include <iterator>
#include <string>
#include <vector>

#include "embeddings/neuron-index.h"
#include "fuzz-files.h"
#include "src/core/error.h"
#include "src/core/hash.h"
#include "src/core/json-file.h"

namespace {

constexpr const char* kIdentity = "fuzz";

// 8 tokens of 4 dimensions, 6 rows of 2 tokens each.
struct TinyIndex {
    std::vector<float> embeddings, probs, norms;
    std::vector<int32_t> ids;
    std::string prefix = (fuzz::temp_dir() / "cache.index").string();
    nlohmann::json meta;
    std::string graph;  // the .hnsw file as saved
    TinyIndex() {
        for (int i = 0; i < 8 * 4; ++i) embeddings.push_back(static_cast<float>((i * 7) % 5) - 2.0f);
        for (int n = 0; n < 6; ++n) ids.push_back(n), ids.push_back((n + 3) % 8), probs.push_back(0.75f), probs.push_back(0.25f);
        norms.assign(6, 1.0f);
        interp::embeddings::NeuronIndexParams p;
        p.sketch_dim = 4, p.M = 4, p.ef_construction = 8;
        interp::embeddings::NeuronIndex::build(rows(), {reinterpret_cast<const uint8_t*>(embeddings.data()), interp::DType::F32, 8, 4}, p, 1)
            .save(prefix, kIdentity);
        meta = interp::json_read_file(prefix + ".json");
        std::ifstream in(prefix + ".hnsw", std::ios::binary);
        graph.assign(std::istreambuf_iterator<char>(in), {});
    }
    interp::embeddings::MixtureRows rows() const { return {6, 2, ids.data(), probs.data(), norms.data()}; }
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    static const TinyIndex tiny;
    if (size == 0) return 0;
    nlohmann::json meta = tiny.meta;
    if (data[0] == 'j') {
        fuzz::write_file(tiny.prefix + ".hnsw", tiny.graph);
        fuzz::write_file(tiny.prefix + ".json", data + 1, size - 1);
    } else {
        fuzz::write_file(tiny.prefix + ".hnsw", data + 1, size - 1);
        interp::Hasher h;
        h.update(data + 1, size - 1);
        meta["graph_xxh3"] = interp::hex64(h.digest());
        interp::json_write_file(tiny.prefix + ".json", meta);
    }
    try {
        const interp::embeddings::NeuronIndex index = interp::embeddings::NeuronIndex::load(tiny.prefix, kIdentity);
        index.search(tiny.rows(), {{1, 4}, {0.5f, 0.5f}}, 3);
    } catch (const interp::Error&) {
    }
    return 0;
}
