#include "embeddings/neuron-index.h"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <mutex>

#include <cblas.h>
#include <hnswlib/hnswlib.h>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/hash.h"
#include "core/json-file.h"
#include "core/mapped-file.h"
#include "core/threads.h"

namespace fs = std::filesystem;

namespace interp {

namespace {

constexpr const char* kSchema = "interp.index/1";

// R (d x r), entries N(0, 1/r), from a splitmix64 stream and Box-Muller: the same for a seed on
// every machine, so a saved index needs only the seed.
std::vector<float> make_projection(int64_t d, int64_t r, uint64_t seed) {
    std::vector<float> R(d * r);
    uint64_t state = seed * 0x9e3779b97f4a7c15ull + 0x632be59bd9b4e019ull;
    auto next = [&] {
        uint64_t z = (state += 0x9e3779b97f4a7c15ull);
        z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
        z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
        return ((z ^ (z >> 31)) >> 11) * 0x1.0p-53 + 0x1.0p-54;  // (0, 1)
    };
    const double scale = 1.0 / std::sqrt(static_cast<double>(r));
    for (size_t i = 0; i < R.size(); i += 2) {
        const double radius = std::sqrt(-2.0 * std::log(next())), angle = 6.283185307179586 * next();
        R[i] = static_cast<float>(scale * radius * std::cos(angle));
        if (i + 1 < R.size()) R[i + 1] = static_cast<float>(scale * radius * std::sin(angle));
    }
    return R;
}

void normalise(float* v, int64_t n) {
    double n2 = 0;
    for (int64_t i = 0; i < n; ++i) n2 += double(v[i]) * v[i];
    if (n2 <= 0) return;
    const float inv = static_cast<float>(1.0 / std::sqrt(n2));
    for (int64_t i = 0; i < n; ++i) v[i] *= inv;
}

uint64_t file_hash(const std::string& path) {
    MappedFile f(path);
    Hasher h;
    h.update(f.data(), f.size());
    return h.digest();
}

}  // namespace

struct NeuronIndex::Impl {
    NeuronIndexParams params;
    int64_t d = 0, rows = 0;
    std::vector<float> projection;  // R, d x r
    std::unique_ptr<hnswlib::InnerProductSpace> space;
    std::unique_ptr<hnswlib::HierarchicalNSW<float>> graph;
    std::mutex search_mutex;  // hnswlib keeps ef in the graph object

    void sketch(const float* q, float* out) const {
        const int64_t r = params.sketch_dim;
        cblas_sgemv(CblasRowMajor, CblasTrans, static_cast<int>(d), static_cast<int>(r), 1.0f, projection.data(),
                    static_cast<int>(r), q, 1, 0.0f, out, 1);
        normalise(out, r);
    }
};

NeuronIndex::NeuronIndex(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
NeuronIndex::~NeuronIndex() = default;
NeuronIndex::NeuronIndex(NeuronIndex&&) noexcept = default;
NeuronIndex& NeuronIndex::operator=(NeuronIndex&&) noexcept = default;
const NeuronIndexParams& NeuronIndex::params() const { return impl_->params; }
int64_t NeuronIndex::size() const { return impl_->rows; }

NeuronIndex NeuronIndex::build(const MixtureRows& m, const TokenEmbeddings& e, const NeuronIndexParams& params,
                               int threads, const std::function<void(int64_t)>& progress) {
    auto impl = std::make_unique<Impl>();
    impl->params = params;
    impl->d = e.dim;
    impl->rows = m.rows;
    const int64_t r = params.sketch_dim, d = e.dim;
    if (r < 2 || params.M < 2 || params.ef_construction < 1) fail("index: sketch_dim, M and ef_construction must be positive");
    impl->projection = make_projection(d, r, params.seed);

    // The vocabulary's sketches, T = E R (V x r), a block of rows at a time.
    std::vector<float> tokens(e.rows * r);
    parallel_for(e.rows, 512, threads, [&](int64_t b, int64_t end) {
        std::vector<float> block((end - b) * d);
        for (int64_t w = b; w < end; ++w) e.row(w, block.data() + (w - b) * d);
        cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasNoTrans, static_cast<int>(end - b), static_cast<int>(r),
                    static_cast<int>(d), 1.0f, block.data(), static_cast<int>(d), impl->projection.data(),
                    static_cast<int>(r), 0.0f, tokens.data() + b * r, static_cast<int>(r));
    });

    impl->space = std::make_unique<hnswlib::InnerProductSpace>(r);
    impl->graph = std::make_unique<hnswlib::HierarchicalNSW<float>>(impl->space.get(), std::max<int64_t>(1, m.rows), params.M,
                                                                    params.ef_construction, params.seed);
    parallel_for(m.rows, 1024, threads, [&](int64_t b, int64_t end) {
        std::vector<float> s(r);
        for (int64_t n = b; n < end; ++n) {
            std::fill(s.begin(), s.end(), 0.0f);
            for (int64_t j = 0; j < m.k; ++j) {
                const float p = m.probs[n * m.k + j];
                const float* t = tokens.data() + static_cast<int64_t>(m.ids[n * m.k + j]) * r;
                for (int64_t x = 0; x < r; ++x) s[x] += p * t[x];
            }
            normalise(s.data(), r);
            impl->graph->addPoint(s.data(), static_cast<hnswlib::labeltype>(n));
        }
        if (progress) progress(end - b);
    });
    return NeuronIndex(std::move(impl));
}

void NeuronIndex::save(const std::string& prefix, const std::string& identity) const {
    const std::string graph_path = prefix + ".hnsw", temp = graph_path + cat(".tmp-", ::getpid());
    impl_->graph->saveIndex(temp);
    if (!fs::exists(temp)) fail(graph_path, ": could not be written");
    const uint64_t size = fs::file_size(temp), hash = file_hash(temp);
    fs::rename(temp, graph_path);
    const auto& p = impl_->params;
    json_write_file(prefix + ".json", {{"schema", kSchema},
                                       {"identity", identity},
                                       {"rows", impl_->rows},
                                       {"d_model", impl_->d},
                                       {"sketch_dim", p.sketch_dim},
                                       {"M", p.M},
                                       {"ef_construction", p.ef_construction},
                                       {"seed", p.seed},
                                       {"graph_file", fs::path(graph_path).filename().string()},
                                       {"graph_bytes", size},
                                       {"graph_xxh3", hex64(hash)}});
}

NeuronIndex NeuronIndex::load(const std::string& prefix, const std::string& identity, const TokenEmbeddings& e) {
    const std::string meta_path = prefix + ".json", graph_path = prefix + ".hnsw";
    if (!fs::exists(meta_path)) fail(meta_path, ": no index here (build one with interp index build)");
    const nlohmann::json j = json_read_file(meta_path);
    if (!j.is_object() || j.value("schema", "") != kSchema)
        fail(meta_path, ": not an interp index of schema ", kSchema, " (rebuild it with interp index build)");
    if (json_get_string(j, "identity", meta_path) != identity)
        fail(meta_path, ": stale: built for another cache or model (", j["identity"].get<std::string>(),
             "); rebuild it with interp index build");
    auto impl = std::make_unique<Impl>();
    impl->params.sketch_dim = json_get_int(j, "sketch_dim", meta_path);
    impl->params.M = json_get_int(j, "M", meta_path);
    impl->params.ef_construction = json_get_int(j, "ef_construction", meta_path);
    impl->params.seed = static_cast<uint64_t>(json_get_int(j, "seed", meta_path));
    impl->rows = json_get_int(j, "rows", meta_path);
    impl->d = json_get_int(j, "d_model", meta_path);
    if (impl->d != e.dim) fail(meta_path, ": built for d_model ", impl->d, ", the model has ", e.dim);
    if (!fs::exists(graph_path)) fail(graph_path, ": missing (rebuild the index with interp index build)");
    if (static_cast<int64_t>(fs::file_size(graph_path)) != json_get_int(j, "graph_bytes", meta_path) ||
        hex64(file_hash(graph_path)) != json_get_string(j, "graph_xxh3", meta_path))
        fail(graph_path, ": damaged (size or hash differs from ", meta_path, "); rebuild it with interp index build");
    impl->projection = make_projection(impl->d, impl->params.sketch_dim, impl->params.seed);
    impl->space = std::make_unique<hnswlib::InnerProductSpace>(impl->params.sketch_dim);
    impl->graph = std::make_unique<hnswlib::HierarchicalNSW<float>>(impl->space.get(), graph_path);
    if (static_cast<int64_t>(impl->graph->cur_element_count) != impl->rows)
        fail(graph_path, ": holds ", impl->graph->cur_element_count, " rows, ", meta_path, " says ", impl->rows);
    return NeuronIndex(std::move(impl));
}

std::vector<int64_t> NeuronIndex::search_sketch(const TokenEmbeddings& e, const float* q, int64_t candidates,
                                                int64_t ef_search) const {
    std::vector<float> s(impl_->params.sketch_dim);
    impl_->sketch(q, s.data());
    std::priority_queue<std::pair<float, hnswlib::labeltype>> found;
    {
        std::lock_guard<std::mutex> lock(impl_->search_mutex);
        impl_->graph->setEf(static_cast<size_t>(std::max(candidates, ef_search)));
        found = impl_->graph->searchKnn(s.data(), static_cast<size_t>(candidates));
    }
    std::vector<int64_t> rows(found.size());
    for (size_t i = rows.size(); i-- > 0; found.pop()) rows[i] = static_cast<int64_t>(found.top().second);
    return rows;
}

std::vector<Hit> NeuronIndex::search(const MixtureRows& m, const TokenEmbeddings& e, const float* q, int64_t k,
                                     int64_t candidates, int64_t ef_search) const {
    return rerank_exact(m, e, q, search_sketch(e, q, std::max(k, candidates), ef_search), k);
}

}  // namespace interp
