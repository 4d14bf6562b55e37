// The projection cache: one safetensors file holding, for every neuron of the projected layers in
// flat-index order (row r is flat index layer_begin * d_ff + r, flat = layer * d_ff + neuron):
//   topk_ids I32 [N, k], topk_probs F32 [N, k], lse F32 [N], sem_norm F32 [N], optional sem [N, d]
// and in __metadata__ the schema "interp.projection/1", the model fingerprint, k, the layer range
// and the options. Readable from Python with the safetensors or numpy libraries (README).
//
// projection_cache_write runs the projection layer by layer; each finished layer is saved as a
// part file in OUT.parts/ (atomically), so an interrupted run continues with --resume losing at
// most the layer in flight. The final file is assembled from the parts, written atomically, and
// the parts are removed. A resumed run is bit-identical to an uninterrupted one.
#pragma once

#include <cstdint>
#include <map>
#include <vector>
#include <string>

#include "embeddings/mixture-search.h"
#include "interp/projection.h"
#include "src/core/safetensors.h"
#include "src/model/checkpoint.h"

namespace interp {

enum class SemStorage { none, f16, f32 };

struct ProjectionCacheParams {
    ProjectionOptions projection;
    int64_t layer_begin = 0;
    int64_t layer_end = -1;              // exclusive; -1: through the last layer
    SemStorage store_sem = SemStorage::none;
    bool resume = false;                 // reuse finished layers of an interrupted run
    bool quiet = false;                  // no progress output
};

// Projects the layers into `out_path` (atomically; resumable through OUT.parts). Unless quiet,
// rank 0 says on stderr which kernel runs and why (projection_kernel_summary), then its progress.
void projection_cache_write(const model::Checkpoint& ck, const std::string& out_path, const ProjectionCacheParams& params);

// A projection cache opened for reading (memory-mapped).
class ProjectionCache {
public:
    explicit ProjectionCache(const std::string& path);  // throws Error on a file that is not one

    // Throws Error unless the cache was computed from this checkpoint (same fingerprint).
    void check_model(const model::Checkpoint& ck) const;

    const std::string& path() const { return file_.path(); }
    const std::string& fingerprint() const { return fingerprint_; }
    const std::map<std::string, std::string>& metadata() const { return file_.metadata(); }
    int64_t k() const { return k_; }
    int64_t rows() const { return rows_; }
    int64_t d_ff() const { return d_ff_; }
    int64_t layer_begin() const { return layer_begin_; }
    int64_t layer_end() const { return layer_end_; }
    bool has_sem() const { return sem_ != nullptr; }
    // The projection options it was made with (its "options" metadata: k, final_norm, unembed,
    // kernel). Throws Error naming the file when they are not what interp project writes.
    ProjectionOptions options() const;

    int32_t topk_id(int64_t row, int64_t j) const;
    float topk_prob(int64_t row, int64_t j) const;
    float lse(int64_t row) const;
    float sem_norm(int64_t row) const;
    // Row r of sem converted to f32 (d_model values); requires has_sem().
    void sem_row(int64_t row, float* out) const;
    // The rows as mixtures of token embeddings, for embeddings/mixture-search.h.
    embeddings::MixtureRows mixture() const;
    // "model=<fingerprint> cache=<hash>": names this cache's contents (its header and samples of
    // its data), so that an index built from it can tell when it is stale.
    std::string identity() const;

private:
    SafetensorsFile file_;
    std::string fingerprint_;
    int64_t k_ = 0, rows_ = 0, d_ff_ = 0, layer_begin_ = 0, layer_end_ = 0, d_model_ = 0;
    const TensorInfo *ids_ = nullptr, *probs_ = nullptr, *lse_ = nullptr, *norm_ = nullptr, *sem_ = nullptr;
    // Copies of the mixture tensors, made only when the file does not align them to 4 bytes.
    std::vector<int32_t> ids_copy_;
    std::vector<float> probs_copy_, norms_copy_;
};

}  // namespace interp
