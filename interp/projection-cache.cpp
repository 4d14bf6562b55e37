#include "interp/projection-cache.h"

#include <algorithm>
#include <charconv>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <memory>
#include <sstream>
#include <vector>

#include "src/core/error.h"
#include "src/core/hash.h"
#include "src/core/progress.h"
#include "src/core/provenance.h"
#include "src/dist/cluster.h"
#include "src/dist/wire.h"

namespace fs = std::filesystem;

namespace interp {

namespace {

constexpr const char* kSchema = "interp.projection/1";
constexpr const char* kPartSchema = "interp.projection-part/1";

const char* sem_storage_name(SemStorage s) { return s == SemStorage::f16 ? "f16" : s == SemStorage::f32 ? "f32" : "none"; }

// Everything that changes the numbers in a cache; a part made under other options is not reused.
std::string options_key(const model::Checkpoint& ck, const ProjectionCacheParams& p) {
    const auto& o = p.projection;
    return cat("k=", o.k, " final_norm=", o.final_norm, " unembed=", o.unembed == Unembed::lm_head ? "lm_head" : "embed_tokens",
               " kernel=", projection_kernel_name(projection_kernel(ck, o)), " sem=", sem_storage_name(p.store_sem));
}

std::string part_path(const fs::path& parts, int64_t layer) {
    char name[64];
    std::snprintf(name, sizeof name, "layer-%05lld.safetensors", static_cast<long long>(layer));
    return (parts / name).string();
}

template <typename T>
SafetensorsWriter::Fill copy_of(const std::vector<T>& v) {
    return [&v](uint8_t* dst) { std::memcpy(dst, v.data(), v.size() * sizeof(T)); };
}

void write_part(const std::string& path, const LayerProjection& r, SemStorage store_sem, const std::string& fingerprint,
                const std::string& key) {
    SafetensorsWriter w;
    w.set_metadata("schema", kPartSchema);
    w.set_metadata("fingerprint", fingerprint);
    w.set_metadata("options", key);
    w.set_metadata("layer", std::to_string(r.layer));
    w.add("topk_ids", DType::I32, {r.neurons, r.k}, copy_of(r.topk_ids));
    w.add("topk_probs", DType::F32, {r.neurons, r.k}, copy_of(r.topk_probs));
    w.add("lse", DType::F32, {r.neurons}, copy_of(r.lse));
    w.add("sem_norm", DType::F32, {r.neurons}, copy_of(r.sem_norm));
    if (store_sem != SemStorage::none) {
        const DType t = store_sem == SemStorage::f16 ? DType::F16 : DType::F32;
        w.add("sem", t, {r.neurons, r.d_model}, [&r, t](uint8_t* dst) { convert_from_f32(t, r.sem.data(), dst, r.sem.size()); });
    }
    w.write(path);
}

// Opens a part left by an earlier run and checks it belongs to this one.
std::unique_ptr<SafetensorsFile> open_part(const std::string& path, const std::string& fingerprint,
                                           const std::string& key, int64_t layer) {
    auto part = std::make_unique<SafetensorsFile>(path);
    const auto& m = part->metadata();
    auto get = [&](const char* k) { auto it = m.find(k); return it == m.end() ? std::string() : it->second; };
    if (get("schema") != kPartSchema) fail(path, ": not a projection part (schema '", get("schema"), "')");
    if (get("fingerprint") != fingerprint)
        fail(path, ": made for another model (fingerprint ", get("fingerprint"), ", this model is ", fingerprint,
             "); delete the .parts folder to start over");
    if (get("options") != key)
        fail(path, ": made with other options (", get("options"), "; now ", key,
             "); resume with the same options or delete the .parts folder");
    if (get("layer") != std::to_string(layer)) fail(path, ": holds layer ", get("layer"), ", expected ", layer);
    return part;
}

// The layers that still need projecting; a part a resumed run already wrote is checked, not redone.
std::vector<int64_t> layers_to_project(const model::Checkpoint& ck, const fs::path& parts, int64_t begin, int64_t end,
                                       const ProjectionCacheParams& p, const std::string& key) {
    std::vector<int64_t> todo;
    for (int64_t l = begin; l < end; ++l) {
        if (p.resume && fs::exists(part_path(parts, l)))
            open_part(part_path(parts, l), ck.fingerprint(), key, l);  // checks it, throws if it is not ours
        else
            todo.push_back(l);
    }
    if (!p.quiet && todo.size() < static_cast<size_t>(end - begin))
        std::fprintf(stderr, "project: resuming, %lld of %lld layers already done\n",
                     static_cast<long long>(end - begin - todo.size()), static_cast<long long>(end - begin));
    return todo;
}

// A piece of a layer's projection on its way to rank 0.
std::string pack(const LayerProjection& r) {
    dist::Packer out;
    out.put(r.layer).put(r.first_neuron).put(r.neurons).put(r.k).put(r.d_model);
    out.put(r.topk_ids).put(r.topk_probs).put(r.lse).put(r.sem_norm).put(r.sem);
    return out.take();
}

LayerProjection unpack(const std::string& bytes) {
    dist::Unpacker in(bytes);
    LayerProjection r;
    in.get(r.layer), in.get(r.first_neuron), in.get(r.neurons), in.get(r.k), in.get(r.d_model);
    in.get(r.topk_ids), in.get(r.topk_probs), in.get(r.lse), in.get(r.sem_norm), in.get(r.sem);
    return r;
}

// Copies a piece into the rows of its layer.
void place(const LayerProjection& piece, LayerProjection& layer) {
    const int64_t row = piece.first_neuron, k = piece.k;
    std::copy(piece.topk_ids.begin(), piece.topk_ids.end(), layer.topk_ids.begin() + row * k);
    std::copy(piece.topk_probs.begin(), piece.topk_probs.end(), layer.topk_probs.begin() + row * k);
    std::copy(piece.lse.begin(), piece.lse.end(), layer.lse.begin() + row);
    std::copy(piece.sem_norm.begin(), piece.sem_norm.end(), layer.sem_norm.begin() + row);
    std::copy(piece.sem.begin(), piece.sem.end(), layer.sem.begin() + row * piece.d_model);
}

// Projects the layers of todo, cut into pieces of kProjectionBlock neurons that are shared out
// over the ranks by their count of neurons (dist::gather); rank 0 puts each layer together and
// writes it as a part file, so an interrupted run loses at most the layers in flight. A rank
// projects each run of one layer's pieces in its share in one pass (one setup, the layer's
// down_proj read once) and sends it as one message, under its first piece's number.
void project_into_parts(const model::Checkpoint& ck, const fs::path& parts, const std::vector<int64_t>& todo,
                        const ProjectionCacheParams& p, const std::string& key) {
    ProjectionOptions options = p.projection;
    options.keep_sem = p.store_sem != SemStorage::none;
    const int64_t d_ff = ck.config().d_ff;
    struct Piece {
        int64_t layer, begin, end;
    };
    std::vector<Piece> pieces;
    std::vector<double> costs;
    for (int64_t l : todo)
        for (int64_t b = 0; b < d_ff; b += kProjectionBlock) {
            pieces.push_back({l, b, std::min(d_ff, b + kProjectionBlock)});
            costs.push_back(static_cast<double>(pieces.back().end - b));
        }
    Progress progress(cat("project (", projection_kernel_name(projection_kernel(ck, options)), ")"), todo.size() * d_ff, "neurons",
                      1.0, p.quiet || !dist::is_root());
    // Rank 0 counts its own neurons block by block as they are projected, the others' as they arrive.
    const std::pair<int64_t, int64_t> own = dist::share(costs, 0, dist::ranks());
    struct Assembly {
        LayerProjection layer;
        int64_t filled = 0;
    };
    std::map<int64_t, Assembly> assembling;  // rank 0: the layers some of whose pieces have arrived
    dist::gather(
        costs,
        [&](int64_t begin, int64_t end, const dist::Emit& emit) {
            for (int64_t u = begin, run_end; u < end; u = run_end) {
                for (run_end = u + 1; run_end < end && pieces[run_end].layer == pieces[u].layer;) ++run_end;
                emit(u, pack(project_neurons(ck, pieces[u].layer, pieces[u].begin, pieces[run_end - 1].end, options,
                                             [&](int64_t n) { progress.advance(n); })));
            }
        },
        [&](int64_t unit, std::string&& bytes) {
            const LayerProjection piece = unpack(bytes);
            Assembly& a = assembling[piece.layer];
            if (a.filled == 0) {
                LayerProjection& l = a.layer;
                l.layer = piece.layer, l.first_neuron = 0, l.neurons = d_ff, l.k = piece.k, l.d_model = piece.d_model;
                l.topk_ids.resize(d_ff * piece.k), l.topk_probs.resize(d_ff * piece.k);
                l.lse.resize(d_ff), l.sem_norm.resize(d_ff);
                l.sem.resize(options.keep_sem ? d_ff * piece.d_model : 0);
            }
            place(piece, a.layer);
            a.filled += piece.neurons;
            if (unit < own.first || unit >= own.second) progress.advance(piece.neurons);
            if (a.filled == d_ff) {
                write_part(part_path(parts, piece.layer), a.layer, p.store_sem, ck.fingerprint(), key);
                assembling.erase(piece.layer);
            }
        });
    progress.finish();
}

void set_cache_metadata(SafetensorsWriter& w, const model::Checkpoint& ck, int64_t begin, int64_t end,
                        const ProjectionCacheParams& p, const std::string& key) {
    const model::LlamaConfig& c = ck.config();
    w.set_metadata("schema", kSchema);
    w.set_metadata("fingerprint", ck.fingerprint());
    w.set_metadata("options", key);
    w.set_metadata("k", std::to_string(std::min<int64_t>(p.projection.k, ck.lm_head().rows())));
    w.set_metadata("layer_begin", std::to_string(begin));
    w.set_metadata("layer_end", std::to_string(end));
    w.set_metadata("d_ff", std::to_string(c.d_ff));
    w.set_metadata("d_model", std::to_string(c.d_model));
    w.set_metadata("vocab_rows", std::to_string(c.vocab_size));
    w.set_metadata("flat_index", "row r is neuron layer_begin * d_ff + r; flat = layer * d_ff + neuron");
    // Where the model was read from, and how the cache was made: not its contents (identity()
    // leaves both out), but what `interp reproduce` needs to make it again.
    w.set_metadata("model_folder", fs::absolute(ck.dir()).lexically_normal().string());
    provenance_note_kernel("projection", projection_kernel_name(projection_kernel(ck, p.projection)));  // also when every layer was resumed
    w.set_metadata("provenance", provenance_json(this_run()).dump());
}

// Each tensor of the cache streams the parts' tensors of that name one after another, a layer at a time.
void add_concatenated_tensors(SafetensorsWriter& w, const std::vector<std::unique_ptr<SafetensorsFile>>& files,
                              int64_t rows) {
    for (const char* name : {"topk_ids", "topk_probs", "lse", "sem_norm", "sem"}) {
        const TensorInfo* first = files.front()->find(name);
        if (!first) continue;
        std::vector<int64_t> shape = first->shape;
        shape[0] = rows;
        w.add_stream(name, first->dtype, shape, [&files, name](const SafetensorsWriter::Write& write) {
            for (const auto& f : files) {
                const TensorInfo* t = f->find(name);
                if (!t) fail(f->path(), ": tensor '", name, "' is missing");
                write(f->data(*t), t->nbytes());
            }
        });
    }
}

// Assembles the cache from the parts, tensor by tensor, a layer at a time.
void assemble_cache(const model::Checkpoint& ck, const fs::path& parts, const std::string& out_path, int64_t begin,
                    int64_t end, const ProjectionCacheParams& p, const std::string& key) {
    std::vector<std::unique_ptr<SafetensorsFile>> files;
    for (int64_t l = begin; l < end; ++l) files.push_back(open_part(part_path(parts, l), ck.fingerprint(), key, l));
    SafetensorsWriter w;
    set_cache_metadata(w, ck, begin, end, p, key);
    add_concatenated_tensors(w, files, (end - begin) * ck.config().d_ff);
    w.write(out_path);
}

}  // namespace

void projection_cache_write(const model::Checkpoint& ck, const std::string& out_path, const ProjectionCacheParams& p) {
    const model::LlamaConfig& c = ck.config();
    const int64_t begin = p.layer_begin, end = p.layer_end < 0 ? c.n_layers : p.layer_end;
    const fs::path parts = out_path + ".parts";
    std::string key;
    std::vector<int64_t> todo;
    // Rank 0 alone holds the parts of an interrupted run; it says which layers remain.
    dist::collective([&] {
        if (begin < 0 || begin >= end || end > c.n_layers)
            fail("project: --layers ", begin, "-", end - 1, " is not a range within [0, ", c.n_layers - 1, "]");
        key = options_key(ck, p);
        if (!dist::is_root()) return;
        if (fs::exists(parts) && !p.resume)
            fail(parts.string(), ": holds layers of an interrupted run; pass --resume to continue it, or delete the folder");
        fs::create_directories(parts);
        todo = layers_to_project(ck, parts, begin, end, p, key);
    });
    dist::Packer todo_bytes;
    todo_bytes.put(todo);
    dist::Unpacker(dist::broadcast(todo_bytes.take())).get(todo);
    // Which kernel runs and why, once the arguments have passed (a refusal stays one line).
    const std::string kernel = projection_kernel_summary(ck, p.projection);
    if (!p.quiet && dist::is_root()) std::fprintf(stderr, "project: %s\n", kernel.c_str());
    project_into_parts(ck, parts, todo, p, key);
    if (!dist::is_root()) return;
    assemble_cache(ck, parts, out_path, begin, end, p, key);  // closes the parts before they are removed
    fs::remove_all(parts);
}

namespace {

// A cache tensor of the expected dtype (sem may also be f16) and shape; null when an optional one is absent.
const TensorInfo* checked_tensor(const SafetensorsFile& file, const std::string& path, const char* name, DType dtype,
                                 const std::vector<int64_t>& shape, bool required) {
    const TensorInfo* t = file.find(name);
    if (!t) {
        if (required) fail(path, ": tensor '", name, "' is missing");
        return nullptr;
    }
    if (t->dtype != dtype && !(std::string(name) == "sem" && t->dtype == DType::F16))
        fail(path, ": tensor '", name, "': dtype ", dtype_name(t->dtype), ", expected ", dtype_name(dtype));
    if (t->shape != shape)
        fail(path, ": tensor '", name, "': shape ", shape_string(t->shape), ", expected ", shape_string(shape));
    return t;
}

}  // namespace

ProjectionCache::ProjectionCache(const std::string& path) : file_(path) {
    const auto& m = file_.metadata();
    auto get = [&](const char* key) {
        auto it = m.find(key);
        if (it == m.end()) fail(path, ": not a projection cache (no '", key, "' in its metadata)");
        return it->second;
    };
    if (get("schema") != kSchema)
        fail(path, ": schema '", get("schema"), "', expected '", kSchema, "' (written by another interp version?)");
    fingerprint_ = get("fingerprint");
    // Each size within what a checkpoint can have, so that the products below cannot overflow.
    auto integer = [&](const char* key, int64_t lo, int64_t hi) {
        const std::string text = get(key);
        int64_t v = 0;
        const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
        if (ec != std::errc() || end != text.data() + text.size() || v < lo || v > hi)
            fail(path, ": metadata '", key, "': expected an integer in [", lo, ", ", hi, "], got '", text, "'");
        return v;
    };
    k_ = integer("k", 1, 1 << 20);
    layer_begin_ = integer("layer_begin", 0, 1 << 16);
    layer_end_ = integer("layer_end", layer_begin_ + 1, 1 << 16);
    d_ff_ = integer("d_ff", 1, 1 << 24);
    d_model_ = integer("d_model", 1, 1 << 20);
    rows_ = (layer_end_ - layer_begin_) * d_ff_;
    auto tensor = [&](const char* name, DType dtype, std::vector<int64_t> shape, bool required) {
        return checked_tensor(file_, path, name, dtype, shape, required);
    };
    ids_ = tensor("topk_ids", DType::I32, {rows_, k_}, true);
    probs_ = tensor("topk_probs", DType::F32, {rows_, k_}, true);
    lse_ = tensor("lse", DType::F32, {rows_}, true);
    norm_ = tensor("sem_norm", DType::F32, {rows_}, true);
    sem_ = tensor("sem", DType::F32, {rows_, d_model_}, false);
    auto copy_if_unaligned = [&](const TensorInfo* t, auto& copy) {
        if (reinterpret_cast<uintptr_t>(file_.data(*t)) % 4 == 0) return;
        copy.resize(t->numel());
        std::memcpy(copy.data(), file_.data(*t), t->nbytes());
    };
    copy_if_unaligned(ids_, ids_copy_);
    copy_if_unaligned(probs_, probs_copy_);
    copy_if_unaligned(norm_, norms_copy_);
}

embeddings::MixtureRows ProjectionCache::mixture() const {
    embeddings::MixtureRows m;
    m.rows = rows_;
    m.k = k_;
    m.ids = ids_copy_.empty() ? reinterpret_cast<const int32_t*>(file_.data(*ids_)) : ids_copy_.data();
    m.probs = probs_copy_.empty() ? reinterpret_cast<const float*>(file_.data(*probs_)) : probs_copy_.data();
    m.norms = norms_copy_.empty() ? reinterpret_cast<const float*>(file_.data(*norm_)) : norms_copy_.data();
    return m;
}

ProjectionOptions ProjectionCache::options() const {
    const auto it = metadata().find("options");
    if (it == metadata().end()) fail(path(), ": records no projection options");
    std::map<std::string, std::string> kv;
    std::istringstream words(it->second);
    for (std::string w; words >> w;)
        if (const size_t eq = w.find('='); eq != std::string::npos) kv[w.substr(0, eq)] = w.substr(eq + 1);
    ProjectionOptions o;
    try {
        o.k = std::stoi(kv.at("k"));
        o.final_norm = kv.at("final_norm") == "1";
        o.unembed = kv.at("unembed") == "embed_tokens" ? Unembed::embed_tokens : Unembed::lm_head;
        o.kernel = kv.at("kernel") == "bf16" ? ProjectionKernel::bf16 : ProjectionKernel::f32;
    } catch (const std::exception&) {
        fail(path(), ": metadata 'options' is not what interp project writes: '", it->second, "'");
    }
    return o;
}

std::string ProjectionCache::identity() const {
    Hasher h;
    for (const auto& [key, value] : file_.metadata())
        if (key != "provenance" && key != "model_folder") h.update(key + "=" + value + "\n");
    for (const auto& t : file_.tensors()) {
        h.update(cat(t.name, " ", dtype_name(t.dtype), " ", shape_string(t.shape), "\n"));
        const uint64_t chunk = std::min<uint64_t>(4096, t.nbytes());
        h.update(file_.data(t), chunk);
        h.update(file_.data(t) + (t.nbytes() - chunk), chunk);
    }
    return cat("model=", fingerprint_, " cache=xxh3:", hex64(h.digest()));
}

void ProjectionCache::check_model(const model::Checkpoint& ck) const {
    if (ck.fingerprint() != fingerprint_)
        fail(path(), ": computed from another model (fingerprint ", fingerprint_, "; ", ck.dir(), " is ", ck.fingerprint(),
             "); run interp project on this model");
}

namespace {
template <typename T>
T load(const uint8_t* base, int64_t index) {
    T v;
    std::memcpy(&v, base + index * sizeof(T), sizeof(T));
    return v;
}
}  // namespace

int32_t ProjectionCache::topk_id(int64_t row, int64_t j) const { return load<int32_t>(file_.data(*ids_), row * k_ + j); }
float ProjectionCache::topk_prob(int64_t row, int64_t j) const { return load<float>(file_.data(*probs_), row * k_ + j); }
float ProjectionCache::lse(int64_t row) const { return load<float>(file_.data(*lse_), row); }
float ProjectionCache::sem_norm(int64_t row) const { return load<float>(file_.data(*norm_), row); }

void ProjectionCache::sem_row(int64_t row, float* out) const {
    const size_t esize = dtype_size(sem_->dtype);
    convert_to_f32(sem_->dtype, file_.data(*sem_) + row * d_model_ * esize, out, d_model_);
}

}  // namespace interp
