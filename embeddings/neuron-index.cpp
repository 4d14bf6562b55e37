#include "embeddings/neuron-index.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <mutex>
#include <unistd.h>

#include <cblas.h>
#include <hnswlib/hnswlib.h>
#include <immintrin.h>
#include <nlohmann/json.hpp>

#include "src/core/error.h"
#include "src/core/gemm-bf16.h"
#include "src/core/hash.h"
#include "src/core/json-file.h"
#include "src/core/mapped-file.h"
#include "src/core/provenance.h"
#include "src/core/safetensors.h"
#include "src/core/threads.h"
#include "src/dist/cluster.h"
#include "src/dist/wire.h"

namespace fs = std::filesystem;

namespace interp::embeddings {

namespace {

constexpr const char* kSchema = "interp.index/1";

// R (d x r), entries N(0, 1/r), from a splitmix64 stream and Box-Muller.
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

// out[i] += a * f16 row[i], the inner loop of a query's token scores.
void add_scaled_f16(float a, const uint16_t* row, float* out, int64_t n) {
    int64_t i = 0;
#if defined(__AVX512F__)
    const __m512 va = _mm512_set1_ps(a);
    for (; i + 16 <= n; i += 16) {
        const __m512 x = _mm512_cvtph_ps(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(row + i)));
        _mm512_storeu_ps(out + i, _mm512_fmadd_ps(va, x, _mm512_loadu_ps(out + i)));
    }
#elif defined(__AVX2__) && defined(__FMA__) && defined(__F16C__)
    const __m256 va = _mm256_set1_ps(a);
    for (; i + 8 <= n; i += 8) {
        const __m256 x = _mm256_cvtph_ps(_mm_loadu_si128(reinterpret_cast<const __m128i*>(row + i)));
        _mm256_storeu_ps(out + i, _mm256_fmadd_ps(va, x, _mm256_loadu_ps(out + i)));
    }
#endif
    for (; i < n; ++i) out[i] += a * f16_to_f32(row[i]);
}

// Identity of a large file without reading all of it: its size and 4 KiB at each end and the middle.
std::string sampled_hash(const std::string& path) {
    MappedFile f(path);
    Hasher h;
    const size_t n = f.size(), chunk = std::min<size_t>(4096, n);
    h.update(&n, sizeof n);
    h.update(f.data(), chunk);
    h.update(f.data() + n / 2 - chunk / 2, chunk);
    h.update(f.data() + n - chunk, chunk);
    return hex64(h.digest());
}

// hnswlib reads its file trusting every size and link in it, so a truncated or foreign .hnsw
// would be read out of bounds (or make hnswlib throw std::runtime_error). Checks the layout
// save() writes for `rows` sketches of `r` floats and M links: the header, every link list inside
// the file, neighbours, labels and levels among the rows.
void check_graph_file(const std::string& path, int64_t rows, int64_t r, int64_t M) {
    struct Header {
        uint64_t offset_level0, max_elements, count, element_size, label_offset, data_offset;
        int32_t max_level;
        uint32_t entry;
        uint64_t max_m, max_m0, m;
        double mult;
        uint64_t ef_construction;
    } h;
    static_assert(sizeof(Header) == 96);
    const MappedFile f(path);
    auto bad = [&](const char* what) { fail(path, ": not the graph of this index (", what, "); rebuild it with interp index build"); };
    if (f.size() < sizeof h) bad("shorter than its header");
    std::memcpy(&h, f.data(), sizeof h);
    const uint64_t links0 = 2 * M * 4 + 4, links = M * 4 + 4, element = links0 + r * 4 + 8;
    if (h.offset_level0 != 0 || h.count != static_cast<uint64_t>(rows) ||
        h.max_elements != static_cast<uint64_t>(std::max<int64_t>(1, rows)) || h.max_m != static_cast<uint64_t>(M) ||
        h.m != static_cast<uint64_t>(M) || h.max_m0 != static_cast<uint64_t>(2 * M) || h.data_offset != links0 ||
        h.label_offset != links0 + r * 4 || h.element_size != element)
        bad("header sizes");
    if (rows > 0 && (h.max_level < 0 || h.entry >= rows)) bad("entry point");
    if (static_cast<uint64_t>(rows) > (f.size() - sizeof h) / element) bad("truncated");
    auto u32 = [&](size_t at) {
        uint32_t v;
        std::memcpy(&v, f.data() + at, 4);
        return v;
    };
    auto neighbours_ok = [&](size_t at, uint64_t most, const std::function<bool(uint32_t)>& ok) {
        const uint16_t n = static_cast<uint16_t>(u32(at) & 0xffff);
        if (n > most) return false;
        for (uint16_t i = 0; i < n; ++i)
            if (!ok(u32(at + 4 + 4 * i))) return false;
        return true;
    };
    std::vector<int64_t> level(rows), upper(rows);  // levels above 0, and where their lists start
    size_t at = sizeof h + rows * element;
    for (int64_t i = 0; i < rows; ++i) {
        if (at + 4 > f.size()) bad("truncated");
        const uint32_t bytes = u32(at);
        if (bytes % links != 0 || bytes / links > static_cast<uint64_t>(h.max_level) || bytes > f.size() - at - 4)
            bad("link lists");
        level[i] = bytes / links, upper[i] = at + 4, at += 4 + bytes;
    }
    if (at != f.size()) bad("size");
    if (rows > 0 && level[h.entry] != h.max_level) bad("entry point");
    for (int64_t i = 0; i < rows; ++i) {
        const size_t base = sizeof h + i * element;
        uint64_t label;
        std::memcpy(&label, f.data() + base + h.label_offset, 8);
        if (label >= static_cast<uint64_t>(rows) || !neighbours_ok(base, 2 * M, [&](uint32_t n) { return n < rows; }))
            bad("level 0 links");
        for (int64_t l = 1; l <= level[i]; ++l)
            if (!neighbours_ok(upper[i] + (l - 1) * links, M, [&](uint32_t n) { return n < rows && level[n] >= l; }))
                bad("upper level links");
    }
}

}  // namespace

struct NeuronIndex::Impl {
    NeuronIndexParams params;
    int64_t vocab = 0, rows = 0;
    // Token tables: owned after build, mapped after load.
    std::vector<float> sketch_own;
    std::vector<uint16_t> gram_own;
    std::vector<int64_t> offsets_own;
    std::vector<int32_t> postings_own;
    std::unique_ptr<SafetensorsFile> tables;
    const float* sketch = nullptr;      // V x r, e(w) R
    const uint16_t* gram = nullptr;     // V x V, f16
    const int64_t* offsets = nullptr;   // V + 1
    const int32_t* postings = nullptr;  // rows holding each token
    std::unique_ptr<hnswlib::InnerProductSpace> space;
    std::unique_ptr<hnswlib::HierarchicalNSW<float>> graph;
    std::mutex search_mutex;  // hnswlib keeps ef in the graph object

    void point_at_owned() {
        sketch = sketch_own.data();
        gram = gram_own.data();
        offsets = offsets_own.data();
        postings = postings_own.data();
    }
};

NeuronIndex::NeuronIndex(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
NeuronIndex::~NeuronIndex() = default;
NeuronIndex::NeuronIndex(NeuronIndex&&) noexcept = default;
NeuronIndex& NeuronIndex::operator=(NeuronIndex&&) noexcept = default;
const NeuronIndexParams& NeuronIndex::params() const { return impl_->params; }
int64_t NeuronIndex::size() const { return impl_->rows; }

namespace {

constexpr int64_t kTokenBlock = 512;     // token rows of the tables per unit of work (shared over ranks)
constexpr int64_t kSketchSlice = 64;     // sketch rows per single-threaded product
constexpr int64_t kGramSlice = 1024;     // Gram columns per single-threaded product
constexpr int64_t kPostingBlock = 4096;  // mixture rows per unit of the posting lists' work

// The vocabulary's embeddings as the products read them: bf16 as stored when the bf16 kernel
// runs, else every row converted to f32 once.
struct TokenMatrix {
    const TokenEmbeddings& e;
    bool bf16;
    std::vector<float> f32;  // V x d, when !bf16

    TokenMatrix(const TokenEmbeddings& embeddings, int threads)
        : e(embeddings), bf16(e.dtype == DType::BF16 && gemm_bf16_available()) {
        if (bf16) return;
        f32.resize(e.rows * e.dim);
        parallel_for(e.rows, 1024, threads, [&](int64_t b, int64_t end) {
            for (int64_t w = b; w < end; ++w) e.row(w, f32.data() + w * e.dim);
        });
    }
};

// Token rows [b, b + n) of the sketches T = E R (n x r) and of the f16 Gram matrix G = E E^T
// (n x V). Each element is summed the same way for any thread count, so the tables do not depend
// on it: OpenBLAS runs single-threaded on fixed slices (its own threading splits the sums by the
// thread count), and gemm_bf16_abt splits its work without changing any sum.
void token_rows(const TokenMatrix& t, const std::vector<float>& R, int64_t r, int64_t b, int64_t n, int threads,
                std::vector<float>& sketch, std::vector<uint16_t>& gram) {
    const int64_t d = t.e.dim, V = t.e.rows;
    std::vector<float> converted, gram32(n * V);
    if (t.bf16) {
        converted.resize(n * d);
        for (int64_t w = b; w < b + n; ++w) t.e.row(w, converted.data() + (w - b) * d);
    }
    const float* rows32 = t.bf16 ? converted.data() : t.f32.data() + b * d;
    sketch.resize(n * r);
    openblas_set_num_threads(1);  // parallel over slices instead
    parallel_for(n, kSketchSlice, threads, [&](int64_t i0, int64_t i1) {
        cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasNoTrans, static_cast<int>(i1 - i0), static_cast<int>(r),
                    static_cast<int>(d), 1.0f, rows32 + i0 * d, static_cast<int>(d), R.data(), static_cast<int>(r), 0.0f,
                    sketch.data() + i0 * r, static_cast<int>(r));
    });
    if (t.bf16) {
        const auto* rows16 = reinterpret_cast<const uint16_t*>(t.e.data);
        gemm_bf16_abt(n, V, d, rows16 + b * d, d, rows16, d, gram32.data(), V, threads);
    } else {
        parallel_for(V, kGramSlice, threads, [&](int64_t c0, int64_t c1) {
            cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasTrans, static_cast<int>(n), static_cast<int>(c1 - c0),
                        static_cast<int>(d), 1.0f, rows32, static_cast<int>(d), t.f32.data() + c0 * d, static_cast<int>(d),
                        0.0f, gram32.data() + c0, static_cast<int>(V));
        });
    }
    gram.resize(n * V);
    convert_from_f32(DType::F16, gram32.data(), gram.data(), n * V);
}

// Units of `block` rows over [0, n), each costing its rows times `weight`.
std::vector<double> block_costs(int64_t n, int64_t block, double weight) {
    std::vector<double> costs;
    for (int64_t b = 0; b < n; b += block) costs.push_back(static_cast<double>(std::min(block, n - b)) * weight);
    return costs;
}

// The vocabulary's sketches and f16 Gram matrix, in blocks of token rows shared out over the
// ranks (dist::gather); rank 0 places each block's rows, the other ranks keep nothing.
void token_tables(const TokenEmbeddings& e, const std::vector<float>& R, int64_t r, int threads, std::vector<float>& sketch,
                  std::vector<uint16_t>& gram) {
    const int64_t V = e.rows;
    if (dist::is_root()) sketch.resize(V * r), gram.resize(V * V);
    dist::gather(
        block_costs(V, kTokenBlock, static_cast<double>(V)),
        [&](int64_t begin, int64_t end, const dist::Emit& emit) {
            if (begin == end) return;
            const TokenMatrix t(e, threads);
            std::vector<float> s;
            std::vector<uint16_t> g;
            for (int64_t u = begin; u < end; ++u) {
                const int64_t b = u * kTokenBlock;
                token_rows(t, R, r, b, std::min(kTokenBlock, V - b), threads, s, g);
                emit(u, dist::Packer().put(s).put(g).take());
            }
        },
        [&](int64_t u, std::string&& bytes) {
            const int64_t b = u * kTokenBlock, n = std::min(kTokenBlock, V - b);
            dist::Unpacker in(bytes);
            std::vector<float> s;
            std::vector<uint16_t> g;
            in.get(s), in.get(g);
            if (static_cast<int64_t>(s.size()) != n * r || static_cast<int64_t>(g.size()) != n * V)
                fail("index: token rows ", b, "-", b + n - 1, " arrived misshapen from another rank");
            std::copy(s.begin(), s.end(), sketch.begin() + b * r);
            std::copy(g.begin(), g.end(), gram.begin() + b * V);
        });
}

// The posting lists of rows [begin, end): how many of them hold each token, then the rows
// holding token 0, those holding token 1, ..., each in row order.
struct RowPostings {
    std::vector<int32_t> counts;  // V
    std::vector<int32_t> rows;
};

RowPostings row_postings(const MixtureRows& m, int64_t V, int64_t begin, int64_t end) {
    RowPostings p;
    p.counts.assign(V, 0);
    for (int64_t i = begin * m.k; i < end * m.k; ++i) {
        const int32_t w = m.ids[i];
        if (w < 0 || w >= V) fail("index: row ", i / m.k, " of the cache holds token ", w, ", outside the vocabulary [0, ", V, ")");
        ++p.counts[w];
    }
    std::vector<int64_t> fill(V, 0);
    for (int64_t w = 1; w < V; ++w) fill[w] = fill[w - 1] + p.counts[w - 1];
    p.rows.resize((end - begin) * m.k);
    for (int64_t n = begin; n < end; ++n)
        for (int64_t j = 0; j < m.k; ++j) p.rows[fill[m.ids[n * m.k + j]]++] = static_cast<int32_t>(n);
    return p;
}

// Posting lists, token -> the rows whose top tokens hold it, in CSR form (offsets has V + 1
// entries), from blocks of rows shared out over the ranks (dist::gather; cheap, one thread each).
// Rank 0 joins the blocks in row order, so each token's rows come out ascending, as one pass over
// every row would list them; the other ranks keep nothing.
void posting_lists(const MixtureRows& m, int64_t V, std::vector<int64_t>& offsets, std::vector<int32_t>& postings) {
    std::vector<RowPostings> blocks((m.rows + kPostingBlock - 1) / kPostingBlock);
    dist::gather(
        block_costs(m.rows, kPostingBlock, 1.0),
        [&](int64_t begin, int64_t end, const dist::Emit& emit) {
            for (int64_t u = begin; u < end; ++u) {
                const RowPostings p = row_postings(m, V, u * kPostingBlock, std::min(m.rows, (u + 1) * kPostingBlock));
                emit(u, dist::Packer().put(p.counts).put(p.rows).take());
            }
        },
        [&](int64_t u, std::string&& bytes) {
            dist::Unpacker in(bytes);
            in.get(blocks[u].counts), in.get(blocks[u].rows);
            const int64_t rows = std::min(m.rows, (u + 1) * kPostingBlock) - u * kPostingBlock;
            if (static_cast<int64_t>(blocks[u].counts.size()) != V || static_cast<int64_t>(blocks[u].rows.size()) != rows * m.k)
                fail("index: the posting lists of rows from ", u * kPostingBlock, " arrived misshapen from another rank");
        });
    if (!dist::is_root()) return;
    offsets.assign(V + 1, 0);
    for (const RowPostings& p : blocks)
        for (int64_t w = 0; w < V; ++w) offsets[w + 1] += p.counts[w];
    for (int64_t w = 0; w < V; ++w) offsets[w + 1] += offsets[w];
    postings.resize(offsets[V]);
    std::vector<int64_t> fill(offsets.begin(), offsets.end() - 1);
    for (const RowPostings& p : blocks) {
        auto from = p.rows.begin();
        for (int64_t w = 0; w < V; ++w) {
            std::copy(from, from + p.counts[w], postings.begin() + fill[w]);
            from += p.counts[w], fill[w] += p.counts[w];
        }
    }
}

// A row's sketch: the p-weighted sum of its top tokens' sketches, normalised.
void row_sketch(const MixtureRows& m, int64_t n, const float* token_sketch, int64_t r, std::vector<float>& s) {
    std::fill(s.begin(), s.end(), 0.0f);
    for (int64_t j = 0; j < m.k; ++j) {
        const float p = m.probs[n * m.k + j];
        const float* t = token_sketch + static_cast<int64_t>(m.ids[n * m.k + j]) * r;
        for (int64_t c = 0; c < r; ++c) s[c] += p * t[c];
    }
    normalise(s.data(), r);
}

}  // namespace

NeuronIndex NeuronIndex::build(const MixtureRows& m, const TokenEmbeddings& e, const NeuronIndexParams& params,
                               int threads, const std::function<void(int64_t)>& progress) {
    auto impl = std::make_unique<Impl>();
    Impl& x = *impl;
    x.params = params;
    x.vocab = e.rows;
    x.rows = m.rows;
    const int64_t r = params.sketch_dim;
    dist::collective([&] {
        if (r < 2 || params.M < 2 || params.ef_construction < 1)
            fail("index: --sketch-dim and --M must be at least 2 and --ef-construction at least 1 (", r, ", ", params.M, " and ",
                 params.ef_construction, " given)");
    });
    token_tables(e, make_projection(e.dim, r, params.seed), r, threads, x.sketch_own, x.gram_own);
    posting_lists(m, e.rows, x.offsets_own, x.postings_own);
    if (!dist::is_root()) return NeuronIndex(std::move(impl));  // rank 0 builds the graph
    x.point_at_owned();

    // The HNSW graph over the rows' sketches.
    x.space = std::make_unique<hnswlib::InnerProductSpace>(r);
    x.graph = std::make_unique<hnswlib::HierarchicalNSW<float>>(x.space.get(), std::max<int64_t>(1, m.rows), params.M,
                                                                params.ef_construction, params.seed);
    parallel_for(m.rows, 1024, threads, [&](int64_t b, int64_t end) {
        std::vector<float> s(r);
        for (int64_t n = b; n < end; ++n) {
            row_sketch(m, n, x.sketch, r, s);
            x.graph->addPoint(s.data(), static_cast<hnswlib::labeltype>(n));
        }
        if (progress) progress(end - b);
    });
    return NeuronIndex(std::move(impl));
}

namespace {

void check_has_graph(const hnswlib::HierarchicalNSW<float>* graph) {
    if (!graph) fail("index: this process built no graph (under MPI only rank 0's build has one: save and search there)");
}

}  // namespace

void NeuronIndex::save(const std::string& prefix, const std::string& identity) const {
    const Impl& x = *impl_;
    check_has_graph(x.graph.get());
    const int64_t V = x.vocab, r = x.params.sketch_dim, nnz = x.offsets[V];
    const std::string graph_path = prefix + ".hnsw", tables_path = prefix + ".tokens.safetensors";
    const std::string graph_temp = graph_path + cat(".tmp-", ::getpid());
    x.graph->saveIndex(graph_temp);
    if (!fs::exists(graph_temp)) fail(graph_path, ": could not be written");
    fs::rename(graph_temp, graph_path);

    // Ordered so that every tensor is aligned to its element size (the data section is 8-aligned).
    SafetensorsWriter w;
    w.set_metadata("schema", "interp.index-tokens/1");
    auto stream = [](const void* data, size_t bytes) {
        return [data, bytes](const SafetensorsWriter::Write& write) { write(data, bytes); };
    };
    w.add_stream("postings_offsets", DType::I64, {V + 1}, stream(x.offsets, (V + 1) * 8));
    w.add_stream("sketch", DType::F32, {V, r}, stream(x.sketch, V * r * 4));
    w.add_stream("postings", DType::I32, {nnz}, stream(x.postings, nnz * 4));
    w.add_stream("gram", DType::F16, {V, V}, stream(x.gram, V * V * 2));
    w.write(tables_path);

    const auto& p = x.params;
    json_write_file(prefix + ".json", {{"schema", kSchema},
                                       {"provenance", provenance_json(this_run())},
                                       {"identity", identity},
                                       {"rows", x.rows},
                                       {"vocab_rows", V},
                                       {"sketch_dim", p.sketch_dim},
                                       {"M", p.M},
                                       {"ef_construction", p.ef_construction},
                                       {"seed", p.seed},
                                       {"graph_file", fs::path(graph_path).filename().string()},
                                       {"graph_xxh3", hex64(file_hash(graph_path))},
                                       {"tokens_file", fs::path(tables_path).filename().string()},
                                       {"tokens_hash", sampled_hash(tables_path)}});
}

namespace {

// The graph and the token tables must be there and hold what the metadata recorded when they were written.
void check_index_files(const nlohmann::json& j, const std::string& meta_path, const std::string& graph_path,
                       const std::string& tables_path) {
    for (const auto& path : {graph_path, tables_path}) {
        if (!fs::exists(path)) fail(path, ": missing (rebuild the index with interp index build)");
        const bool same = path == graph_path ? hex64(file_hash(path)) == json_get_string(j, "graph_xxh3", meta_path)
                                             : sampled_hash(path) == json_get_string(j, "tokens_hash", meta_path);
        if (!same) fail(path, ": damaged (its contents differ from what ", meta_path, " records); rebuild it with interp index build");
    }
}

}  // namespace

NeuronIndex NeuronIndex::load(const std::string& prefix, const std::string& identity) {
    const std::string meta_path = prefix + ".json", graph_path = prefix + ".hnsw",
                      tables_path = prefix + ".tokens.safetensors";
    if (!fs::exists(meta_path)) fail(meta_path, ": no index here (build one with interp index build)");
    const nlohmann::json j = json_read_file(meta_path);
    // value() would throw nlohmann's type_error for a schema that is not a string
    if (!j.is_object() || !j.contains("schema") || !j["schema"].is_string() || j["schema"].get<std::string>() != kSchema)
        fail(meta_path, ": not an interp index of schema ", kSchema, " (rebuild it with interp index build)");
    if (json_get_string(j, "identity", meta_path) != identity)
        fail(meta_path, ": stale: built for another cache or model (", j["identity"].get<std::string>(),
             "); rebuild it with interp index build");
    auto impl = std::make_unique<Impl>();
    Impl& x = *impl;
    x.params.sketch_dim = json_get_int(j, "sketch_dim", meta_path);
    x.params.M = json_get_int(j, "M", meta_path);
    x.params.ef_construction = json_get_int(j, "ef_construction", meta_path);
    x.params.seed = static_cast<uint64_t>(json_get_int(j, "seed", meta_path));
    x.rows = json_get_int(j, "rows", meta_path);
    x.vocab = json_get_int(j, "vocab_rows", meta_path);
    check_index_files(j, meta_path, graph_path, tables_path);
    const int64_t V = x.vocab, r = x.params.sketch_dim;
    if (V < 1 || V > (int64_t(1) << 31) || r < 2 || r > 65536 || x.params.M < 2 || x.params.M > 10000 || x.rows < 0)
        fail(meta_path, ": vocab_rows, sketch_dim, M or rows out of range (rebuild it with interp index build)");
    x.tables = std::make_unique<SafetensorsFile>(tables_path);
    auto table = [&](const char* name, DType dtype, std::vector<int64_t> shape) {
        const TensorInfo* t = x.tables->find(name);
        if (!t || t->dtype != dtype || (!shape.empty() && t->shape != shape))
            fail(tables_path, ": tensor '", name, "' is missing or misshapen (rebuild the index)");
        if (reinterpret_cast<uintptr_t>(x.tables->data(*t)) % dtype_size(dtype) != 0)
            fail(tables_path, ": tensor '", name, "' is not aligned (rebuild the index)");
        return x.tables->data(*t);
    };
    x.offsets = reinterpret_cast<const int64_t*>(table("postings_offsets", DType::I64, {V + 1}));
    x.sketch = reinterpret_cast<const float*>(table("sketch", DType::F32, {V, r}));
    x.postings = reinterpret_cast<const int32_t*>(table("postings", DType::I32, {}));
    x.gram = reinterpret_cast<const uint16_t*>(table("gram", DType::F16, {V, V}));
    x.space = std::make_unique<hnswlib::InnerProductSpace>(r);
    check_graph_file(graph_path, x.rows, r, x.params.M);
    try {
        x.graph = std::make_unique<hnswlib::HierarchicalNSW<float>>(x.space.get(), graph_path);
    } catch (const std::exception& e) {
        fail(graph_path, ": ", e.what());
    }
    return NeuronIndex(std::move(impl));
}

namespace {

// s[w] = e(w) . q / |q| for every token w, from rows of G; |q|^2 = a^T G a.
std::vector<float> query_token_scores(const TokenMixture& q, const uint16_t* gram, int64_t V) {
    std::vector<float> s(V, 0.0f);
    double qq = 0;
    for (size_t i = 0; i < q.ids.size(); ++i) {
        add_scaled_f16(q.weights[i], gram + static_cast<int64_t>(q.ids[i]) * V, s.data(), V);
        for (size_t j = 0; j < q.ids.size(); ++j)
            qq += double(q.weights[i]) * q.weights[j] * f16_to_f32(gram[static_cast<int64_t>(q.ids[i]) * V + q.ids[j]]);
    }
    const float inv = qq > 0 ? static_cast<float>(1.0 / std::sqrt(qq)) : 0.0f;
    for (float& v : s) v *= inv;
    return s;
}

// The query's sketch: its tokens' sketches, weighted, normalised.
std::vector<float> query_sketch(const TokenMixture& q, const float* token_sketch, int64_t r) {
    std::vector<float> sketch(r, 0.0f);
    for (size_t i = 0; i < q.ids.size(); ++i)
        for (int64_t c = 0; c < r; ++c) sketch[c] += q.weights[i] * token_sketch[static_cast<int64_t>(q.ids[i]) * r + c];
    normalise(sketch.data(), r);
    return sketch;
}

// The tokens whose posting lists are read: the query's own, heaviest first, then the 8 nearest to it.
std::vector<int32_t> posting_tokens(const TokenMixture& q, const std::vector<float>& s) {
    std::vector<size_t> own(q.ids.size());
    for (size_t i = 0; i < own.size(); ++i) own[i] = i;
    std::stable_sort(own.begin(), own.end(), [&](size_t a, size_t b) { return q.weights[a] > q.weights[b]; });
    std::vector<int32_t> tokens;
    for (size_t i : own) tokens.push_back(q.ids[i]);
    for (const Hit& h : top_hits(s.data(), static_cast<int64_t>(s.size()), 8)) tokens.push_back(static_cast<int32_t>(h.row));
    return tokens;
}

// Rows to score exactly, each once, in the order they were found.
struct CandidateRows {
    std::vector<int64_t> rows;
    std::vector<bool> seen;

    explicit CandidateRows(int64_t n) : seen(n, false) {}
    void take(int64_t row) {
        if (!seen[row]) seen[row] = true, rows.push_back(row);
    }
};

// The k best candidates by their exact cosine, k lookups into s each.
std::vector<Hit> best_by_cosine(const MixtureRows& m, const std::vector<float>& s, const std::vector<int64_t>& candidates,
                                int64_t k) {
    std::vector<float> scores(candidates.size());
    for (size_t i = 0; i < candidates.size(); ++i) {
        const int64_t n = candidates[i];
        double dot = 0;
        for (int64_t j = 0; j < m.k; ++j) dot += double(m.probs[n * m.k + j]) * s[m.ids[n * m.k + j]];
        scores[i] = m.norms[n] > 0 ? static_cast<float>(dot / m.norms[n]) : 0.0f;
    }
    std::vector<Hit> hits = top_hits(scores.data(), static_cast<int64_t>(scores.size()), k);
    for (auto& h : hits) h.row = candidates[h.row];
    return hits;
}

}  // namespace

std::vector<Hit> NeuronIndex::search(const MixtureRows& m, const TokenMixture& q, int64_t k, int64_t graph_candidates,
                                     int64_t posting_cap) const {
    const Impl& x = *impl_;
    check_has_graph(x.graph.get());
    const int64_t V = x.vocab, r = x.params.sketch_dim;
    if (m.rows != x.rows) fail("index: built over ", x.rows, " rows, asked about ", m.rows);
    for (int32_t t : q.ids)
        if (t < 0 || t >= V) fail("index: query token ", t, " outside the vocabulary [0, ", V, ")");
    const std::vector<float> s = query_token_scores(q, x.gram, V);

    // Candidates: the graph's nearest in sketch space, then the rows holding the posting tokens.
    CandidateRows candidates(m.rows);
    {
        const std::vector<float> sketch = query_sketch(q, x.sketch, r);
        std::lock_guard<std::mutex> lock(impl_->search_mutex);
        x.graph->setEf(static_cast<size_t>(std::max<int64_t>(graph_candidates, k)));
        auto found = x.graph->searchKnn(sketch.data(), static_cast<size_t>(std::max<int64_t>(graph_candidates, k)));
        for (; !found.empty(); found.pop()) candidates.take(static_cast<int64_t>(found.top().second));
    }
    const size_t from_graph = candidates.rows.size();
    for (int32_t t : posting_tokens(q, s))
        for (int64_t i = x.offsets[t];
             i < x.offsets[t + 1] && static_cast<int64_t>(candidates.rows.size() - from_graph) < posting_cap; ++i)
            candidates.take(x.postings[i]);
    return best_by_cosine(m, s, candidates.rows, k);
}

}  // namespace interp::embeddings
