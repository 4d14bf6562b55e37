#include "interp/projection.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <memory>

#include <cblas.h>
#include <immintrin.h>

#include "src/core/error.h"
#include "src/core/gemm-bf16.h"
#include "src/core/provenance.h"
#include "src/core/threads.h"
#include "src/core/vec-math.h"
#include "src/model/norm.h"

// GCC 12's AVX-512 headers trip its own uninitialised-value warnings (_mm512_undefined_ps).
#pragma GCC diagnostic ignored "-Wuninitialized"
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"

namespace interp {

namespace {

constexpr int64_t kVocabTile = 8192;    // W_out rows per GEMM: the logits tile is kProjectionBlock x 8192 f32
// f32 path: W_out rows per single-threaded sgemm. Any width gives the same bits (OpenBLAS sums
// each logit along K alike); 2048 packs A a quarter as often as 512 did, 8% faster per layer.
constexpr int64_t kTokenSlice = 2048;

// Running softmax statistics and top-k of one neuron, folded tile by tile over the vocabulary.
struct NeuronState {
    float max = -std::numeric_limits<float>::infinity();
    double sum = 0.0;  // sum of exp(z - max) so far
    int count = 0;     // entries of the top-k filled
};

// Inserts (value, id) into the descending top-k arrays; equal values keep the earlier (lower) id first.
inline void topk_insert(float value, int32_t id, int k, int& count, float* vals, int32_t* ids) {
    int pos = count < k ? count : k - 1;
    if (count == k && !(value > vals[k - 1])) return;
    while (pos > 0 && vals[pos - 1] < value) {
        vals[pos] = vals[pos - 1];
        ids[pos] = ids[pos - 1];
        --pos;
    }
    vals[pos] = value;
    ids[pos] = id;
    if (count < k) ++count;
}

// The lanes set in `mask` (lane j: z[i + j] was above the threshold when its vector was compared)
// into the top-k in lane order, each checked again against the threshold as it rises.
inline void topk_lanes(unsigned mask, const float* z, int64_t i, int32_t first_id, int k, NeuronState& st, float* vals, int32_t* ids,
                       float& threshold) {
    while (mask) {
        const int lane = __builtin_ctz(mask);
        mask &= mask - 1;
        if (z[i + lane] > threshold) {
            topk_insert(z[i + lane], first_id + static_cast<int32_t>(i + lane), k, st.count, vals, ids);
            if (st.count == k) threshold = vals[k - 1];
        }
    }
}

// Folds one tile of a neuron's logits, z[0..n) for token ids first_id.., into its state.
void fold_tile(const float* z, int64_t n, int32_t first_id, int k, NeuronState& st, float* vals, int32_t* ids) {
    float tile_max = -std::numeric_limits<float>::infinity();
    int64_t i = 0;
#if defined(__AVX512F__)
    __m512 vmax = _mm512_set1_ps(tile_max);
    for (; i + 16 <= n; i += 16) vmax = _mm512_max_ps(vmax, _mm512_loadu_ps(z + i));
    tile_max = _mm512_reduce_max_ps(vmax);
#elif defined(INTERP_VEC8)
    __m256 vmax = _mm256_set1_ps(tile_max);
    for (; i + 8 <= n; i += 8) vmax = _mm256_max_ps(vmax, _mm256_loadu_ps(z + i));
    alignas(32) float lanes[8];
    _mm256_store_ps(lanes, vmax);
    for (float v : lanes) tile_max = std::max(tile_max, v);
#endif
    for (; i < n; ++i) tile_max = std::max(tile_max, z[i]);
    if (tile_max > st.max) {
        st.sum *= std::exp(static_cast<double>(st.max) - tile_max);
        st.max = tile_max;
    }

    double tile_sum = 0.0;
    float threshold = st.count < k ? -std::numeric_limits<float>::infinity() : vals[k - 1];
    i = 0;
#if defined(__AVX512F__)
    const __m512 vm = _mm512_set1_ps(st.max);
    __m512 acc[4] = {_mm512_setzero_ps(), _mm512_setzero_ps(), _mm512_setzero_ps(), _mm512_setzero_ps()};
    for (; i + 16 <= n; i += 16) {
        const __m512 v = _mm512_loadu_ps(z + i);
        acc[(i >> 4) & 3] = _mm512_add_ps(acc[(i >> 4) & 3], exp_nonpositive(_mm512_sub_ps(v, vm)));
        topk_lanes(_mm512_cmp_ps_mask(v, _mm512_set1_ps(threshold), _CMP_GT_OQ), z, i, first_id, k, st, vals, ids, threshold);
    }
    for (const __m512& a : acc) tile_sum += _mm512_reduce_add_ps(a);
#elif defined(INTERP_VEC8)
    const __m256 vm = _mm256_set1_ps(st.max);
    __m256 acc[4] = {_mm256_setzero_ps(), _mm256_setzero_ps(), _mm256_setzero_ps(), _mm256_setzero_ps()};
    for (; i + 8 <= n; i += 8) {
        const __m256 v = _mm256_loadu_ps(z + i);
        acc[(i >> 3) & 3] = _mm256_add_ps(acc[(i >> 3) & 3], exp_nonpositive(_mm256_sub_ps(v, vm)));
        topk_lanes(static_cast<unsigned>(_mm256_movemask_ps(_mm256_cmp_ps(v, _mm256_set1_ps(threshold), _CMP_GT_OQ))), z, i, first_id, k, st,
                   vals, ids, threshold);
    }
    for (const __m256& a : acc) {
        _mm256_store_ps(lanes, a);
        float s = 0;
        for (float v : lanes) s += v;
        tile_sum += s;
    }
#endif
    for (; i < n; ++i) {
        tile_sum += std::exp(static_cast<double>(z[i]) - st.max);
        if (z[i] > threshold) {
            topk_insert(z[i], first_id + static_cast<int32_t>(i), k, st.count, vals, ids);
            if (st.count == k) threshold = vals[k - 1];
        }
    }
    st.sum += tile_sum;
}

// One layer's projection in progress: what it reads, how, and the buffers of one block of
// neurons (value vectors A, a tile of logits, the running top-k and softmax statistics).
struct LayerWork {
    const model::WeightView& down;   // layers.l.mlp.down_proj [d, d_ff]
    const model::WeightView& w_out;  // the unembedding [vocab, d]
    const model::WeightView& embed;  // embed_tokens, for the semantic embeddings
    ProjectionKernel kernel;
    int threads, k;
    int64_t d, d_ff, vocab;
    int64_t block, tile;           // neurons per GEMM, W_out rows per GEMM
    bool final_norm, w_direct;     // w_direct: F32 W_out read in place from the map
    double eps;                    // the final norm's epsilon
    std::vector<float> norm_weight;
    std::vector<uint16_t> a16;     // bf16 kernel: value vectors as rows
    std::vector<uint16_t> w16;     // bf16 kernel on a quantised W_out: a tile of it dequantised to bf16
    std::vector<float> a32, w32, logits, top_vals;
    std::vector<NeuronState> states;

    LayerWork(const model::Checkpoint& ck, int64_t layer, const ProjectionOptions& o);
};

LayerWork::LayerWork(const model::Checkpoint& ck, int64_t layer, const ProjectionOptions& o)
    : down(ck.layer(layer, model::LayerWeight::down_proj)),
      w_out(o.unembed == Unembed::lm_head ? ck.lm_head() : ck.embed_tokens()),
      embed(ck.embed_tokens()),
      kernel(projection_kernel(ck, o)),
      threads(thread_count(o.threads)),
      k(static_cast<int>(std::min<int64_t>(o.k, w_out.rows()))),
      d(ck.config().d_model),
      d_ff(ck.config().d_ff),
      vocab(w_out.rows()),
      block(std::min(kProjectionBlock, d_ff)),
      tile(std::min(kVocabTile, vocab)),
      final_norm(o.final_norm),
      w_direct(w_out.dtype == DType::F32 && reinterpret_cast<uintptr_t>(w_out.data) % 4 == 0),
      eps(ck.config().rms_norm_eps),
      norm_weight(d, 1.0f) {
    if (final_norm) convert_to_f32(ck.final_norm().dtype, ck.final_norm().data, norm_weight.data(), d);
    logits.resize(block * tile);
    top_vals.resize(block * k);
    if (kernel == ProjectionKernel::bf16) a16.resize(block * d);
    // The bf16 kernel takes bf16 value vectors as they are, others (normalised, dequantised) via f32.
    if (kernel == ProjectionKernel::f32 || final_norm || down.dtype != DType::BF16) a32.resize(block * d);
    if (kernel == ProjectionKernel::f32 && !w_direct) w32.resize(tile * d);
    if (kernel == ProjectionKernel::bf16 && w_out.dtype != DType::BF16) w16.resize(tile * d);
    states.resize(block);
}

// The model's final RMSNorm applied to one value vector in place (--final-norm).
void final_norm_apply(const LayerWork& w, float* row) { model::rms_norm(row, 1, w.d, w.norm_weight.data(), w.eps, row); }

// The value vectors of neurons [i0, i0 + nb) as rows of A (a16 for the bf16 kernel, else a32):
// the columns of down_proj, transposed 64 neurons at a time so that down_proj is read in
// contiguous runs, after the final norm when asked for.
void value_vectors_load(LayerWork& w, int64_t i0, int64_t nb) {
    const int64_t d = w.d, d_ff = w.d_ff;
    if (dtype_block(w.down.dtype) > 1) {
        // A block type (GGUF): each row of down_proj dequantised over the blocks that cover
        // [i0, i0 + nb), then spread into the neurons' rows of A.
        const int64_t block = dtype_block(w.down.dtype), b0 = i0 / block * block, b1 = std::min(d_ff, (i0 + nb + block - 1) / block * block);
        const uint64_t stride = dtype_bytes(w.down.dtype, d_ff);
        parallel_for(d, 16, w.threads, [&](int64_t j0, int64_t j1) {
            std::vector<float> run(b1 - b0);
            for (int64_t j = j0; j < j1; ++j) {
                convert_to_f32(w.down.dtype, w.down.data + j * stride + dtype_bytes(w.down.dtype, b0), run.data(), b1 - b0);
                for (int64_t i = 0; i < nb; ++i) w.a32[i * d + j] = run[i0 - b0 + i];
            }
        });
        parallel_for(nb, 64, w.threads, [&](int64_t b, int64_t e) {
            for (int64_t i = b; i < e; ++i) {
                float* row = w.a32.data() + i * d;
                if (w.final_norm) final_norm_apply(w, row);
                if (w.kernel == ProjectionKernel::bf16) convert_from_f32(DType::BF16, row, w.a16.data() + i * d, d);
            }
        });
        return;
    }
    parallel_for(nb, 64, w.threads, [&](int64_t b, int64_t e) {
        const int64_t width = e - b;
        const size_t esize = dtype_size(w.down.dtype);
        std::vector<float> run(width);
        if (w.kernel == ProjectionKernel::bf16 && !w.final_norm) {
            // bf16 to bf16: copy the bits, 16 rows of down_proj at a time so each neuron's
            // row of A is written 32 bytes at a time.
            for (int64_t j0 = 0; j0 < d; j0 += 16) {
                const int64_t rows = std::min<int64_t>(16, d - j0);
                for (int64_t i = 0; i < width; ++i)
                    for (int64_t t = 0; t < rows; ++t)
                        std::memcpy(&w.a16[(b + i) * d + j0 + t], w.down.data + ((j0 + t) * d_ff + i0 + b + i) * 2, 2);
            }
            return;
        }
        for (int64_t j = 0; j < d; ++j) {
            convert_to_f32(w.down.dtype, w.down.data + (j * d_ff + i0 + b) * esize, run.data(), width);
            for (int64_t i = 0; i < width; ++i) w.a32[(b + i) * d + j] = run[i];
        }
        for (int64_t i = b; i < e; ++i) {
            float* row = w.a32.data() + i * d;
            if (w.final_norm) final_norm_apply(w, row);
            if (w.kernel == ProjectionKernel::bf16) convert_from_f32(DType::BF16, row, w.a16.data() + i * d, d);
        }
    });
}

// logits[nb, vt] = A W_out[r0 .. r0 + vt)^T.
void logits_tile(LayerWork& w, int64_t nb, int64_t r0, int64_t vt) {
    const int64_t d = w.d;
    if (w.kernel == ProjectionKernel::bf16) {
        const uint16_t* rows = reinterpret_cast<const uint16_t*>(w.w_out.data) + r0 * d;
        if (!w.w16.empty()) {  // a block type: its rows dequantised and rounded to bf16, once per block of neurons
            parallel_for(vt, 256, w.threads, [&](int64_t b, int64_t e) {
                std::vector<float> row(d);
                for (int64_t r = b; r < e; ++r) {
                    convert_to_f32(w.w_out.dtype, w.w_out.data + dtype_bytes(w.w_out.dtype, (r0 + r) * d), row.data(), d);
                    convert_from_f32(DType::BF16, row.data(), w.w16.data() + r * d, d);
                }
            });
            rows = w.w16.data();
        }
        gemm_bf16_abt(nb, vt, d, w.a16.data(), d, rows, d, w.logits.data(), vt, w.threads);
        return;
    }
    const float* rows;
    if (w.w_direct) {
        rows = reinterpret_cast<const float*>(w.w_out.data) + r0 * d;
    } else {
        parallel_for(vt, 256, w.threads, [&](int64_t b, int64_t e) {
            convert_to_f32(w.w_out.dtype, w.w_out.data + dtype_bytes(w.w_out.dtype, (r0 + b) * d), w.w32.data() + b * d,
                           (e - b) * d);
        });
        rows = w.w32.data();
    }
    // Single-threaded products over fixed slices of the tile's tokens, so that each logit is summed
    // the same way for any thread count (OpenBLAS's own threading splits the work by it).
    parallel_for(vt, kTokenSlice, w.threads, [&](int64_t b, int64_t e) {
        cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasTrans, static_cast<int>(nb), static_cast<int>(e - b), static_cast<int>(d),
                    1.0f, w.a32.data(), static_cast<int>(d), rows + b * d, static_cast<int>(d), 0.0f, w.logits.data() + b,
                    static_cast<int>(vt));
    });
}

// Folds the tile of logits (token ids r0 ..) into each neuron's softmax statistics and top-k; the
// block's neurons are rows row0 .. of out.
void logits_fold(LayerWork& w, int64_t row0, int64_t nb, int64_t r0, int64_t vt, LayerProjection& out) {
    parallel_for(nb, 16, w.threads, [&](int64_t b, int64_t e) {
        for (int64_t i = b; i < e; ++i)
            fold_tile(w.logits.data() + i * vt, vt, static_cast<int32_t>(r0), w.k, w.states[i], w.top_vals.data() + i * w.k,
                      out.topk_ids.data() + (row0 + i) * w.k);
    });
}

// Once the whole vocabulary is folded: each neuron's log-sum-exp, top-k probabilities and
// semantic embedding sem = sum_topk p(w) e(w) (its norm, and the vector when kept).
void block_finish(const LayerWork& w, int64_t row0, int64_t nb, bool keep_sem, LayerProjection& out) {
    const int64_t d = w.d;
    const int k = w.k;
    parallel_for(nb, 16, w.threads, [&](int64_t b, int64_t e) {
        std::vector<float> row(d), sem(d);
        for (int64_t i = b; i < e; ++i) {
            const NeuronState& st = w.states[i];
            const double lse = st.max + std::log(st.sum);
            // NaN or infinity in the weights makes every probability meaningless: refuse the file.
            if (!std::isfinite(lse))
                fail(w.down.file, ": neuron ", out.layer, ":", out.first_neuron + row0 + i, " projects to non-finite logits (",
                     w.down.name, "'s column ", out.first_neuron + row0 + i, ", or ", w.w_out.name, ", holds NaN or infinity)");
            out.lse[row0 + i] = static_cast<float>(lse);
            std::fill(sem.begin(), sem.end(), 0.0f);
            for (int j = 0; j < k; ++j) {
                const float p = static_cast<float>(std::exp(double(w.top_vals[i * k + j]) - lse));
                out.topk_probs[(row0 + i) * k + j] = p;
                w.embed.row_to_f32(out.topk_ids[(row0 + i) * k + j], row.data());
                for (int64_t x = 0; x < d; ++x) sem[x] += p * row[x];
            }
            double norm2 = 0;
            for (float x : sem) norm2 += double(x) * x;
            out.sem_norm[row0 + i] = static_cast<float>(std::sqrt(norm2));
            if (keep_sem) std::copy(sem.begin(), sem.end(), out.sem.begin() + (row0 + i) * d);
        }
    });
}

LayerProjection layer_projection_alloc(const LayerWork& w, int64_t layer, int64_t first, int64_t count, bool keep_sem) {
    LayerProjection out;
    out.layer = layer;
    out.first_neuron = first;
    out.neurons = count;
    out.k = w.k;
    out.d_model = w.d;
    out.topk_ids.resize(count * w.k);
    out.topk_probs.resize(count * w.k);
    out.lse.resize(count);
    out.sem_norm.resize(count);
    if (keep_sem) out.sem.resize(count * w.d);
    return out;
}

}  // namespace

const char* projection_kernel_name(ProjectionKernel k) { return k == ProjectionKernel::bf16 ? "bf16" : "f32"; }

std::string projection_kernel_summary(const model::Checkpoint& ck, const ProjectionOptions& o) {
    const ProjectionKernel k = projection_kernel(ck, o);
    const model::WeightView& w_out = o.unembed == Unembed::lm_head ? ck.lm_head() : ck.embed_tokens();
    std::vector<DType> seen;  // the layers' down_proj types, each once (Q6_K/Q4_K in a Q4_K_M file)
    for (int64_t l = 0; l < ck.config().n_layers; ++l)
        if (const DType t = ck.layer(l, model::LayerWeight::down_proj).dtype; std::find(seen.begin(), seen.end(), t) == seen.end())
            seen.push_back(t);
    const bool down_bf16 = seen == std::vector<DType>{DType::BF16};
    std::string down_types;
    for (const DType t : seen) down_types += cat(down_types.empty() ? "" : "/", dtype_name(t));
    const std::string weights = cat(down_types, " down_proj, ", dtype_name(w_out.dtype), " ", w_out.name);
    const char* cpu = gemm_bf16_available() ? "AVX512-BF16 found" : "this CPU lacks AVX512-BF16";
    if (k == ProjectionKernel::bf16) {
        const bool in_place = down_bf16 && w_out.dtype == DType::BF16;
        return cat("kernel bf16 (vdpbf16ps): ", cpu, "; ", weights, in_place ? " read in place" : " dequantised to bf16 a tile at a time",
                   "; bench/projection measures it against the same run's sgemm");
    }
    const char* why = o.kernel == ProjectionKernel::f32 ? "--kernel f32 asked for"
                      : o.final_norm && gemm_bf16_available() ? "--final-norm keeps the normalised vectors in f32"
                                                               : gemm_bf16_available() ? "the weights are not BF16 or quantised" : cpu;
    return cat("kernel f32 (OpenBLAS sgemm, ", openblas_get_corename(), " kernels, ", kTokenSlice, "-token slices): ", why, "; ",
               weights, w_out.dtype == DType::F32 ? "" : " converted a tile at a time",
               "; its floor is OpenBLAS's sgemm of the same logits");
}

ProjectionKernel projection_kernel(const model::Checkpoint& ck, const ProjectionOptions& o) {
    const model::WeightView& w_out = o.unembed == Unembed::lm_head ? ck.lm_head() : ck.embed_tokens();
    // BF16 weights go to the bf16 kernel as they are; quantised ones (GGUF's block types) are
    // dequantised and rounded to bf16, whose error (2^-9 relative) is a small part of theirs.
    const auto bf16_able = [](DType t) { return t == DType::BF16 || dtype_block(t) > 1; };
    bool bf16_weights = bf16_able(w_out.dtype);
    for (int64_t l = 0; l < ck.config().n_layers; ++l)
        bf16_weights = bf16_weights && bf16_able(ck.layer(l, model::LayerWeight::down_proj).dtype);
    switch (o.kernel) {
        case ProjectionKernel::f32: return ProjectionKernel::f32;
        case ProjectionKernel::bf16:
            if (!bf16_weights)
                fail(ck.dir(), ": --kernel bf16 needs BF16 or quantised weights (these are ", dtype_name(w_out.dtype), ")");
            if (!gemm_bf16_available()) fail("--kernel bf16: this CPU lacks AVX512-BF16 (use --kernel f32)");
            return ProjectionKernel::bf16;
        case ProjectionKernel::automatic:
            // With the final norm the normalised vectors are no longer bf16 numbers; rounding them
            // would cost accuracy, so the exact f32 path is taken unless bf16 is asked for.
            return bf16_weights && !o.final_norm && gemm_bf16_available() ? ProjectionKernel::bf16
                                                                          : ProjectionKernel::f32;
    }
    return ProjectionKernel::f32;
}

LayerProjection project_neurons(const model::Checkpoint& ck, int64_t layer, int64_t begin, int64_t end, const ProjectionOptions& o,
                                const std::function<void(int64_t)>& progress) {
    const model::LlamaConfig& c = ck.config();
    if (layer < 0 || layer >= c.n_layers) fail("project: layer ", layer, " out of range [0, ", c.n_layers, ")");
    if (end < 0) end = c.d_ff;
    if (begin < 0 || begin >= end || end > c.d_ff) fail("project: neurons ", begin, "-", end - 1, " out of range [0, ", c.d_ff, ")");
    if (o.k < 1) fail("project: --k must be at least 1");
    LayerWork w(ck, layer, o);
    provenance_note_kernel("projection", projection_kernel_name(w.kernel));
    openblas_set_num_threads(1);  // parallel over token slices instead (logits_tile)
    LayerProjection out = layer_projection_alloc(w, layer, begin, end - begin, o.keep_sem);
    // Neurons in blocks, the vocabulary in tiles: a tile of logits is folded while it is in cache.
    for (int64_t i0 = begin; i0 < end; i0 += w.block) {
        const int64_t nb = std::min(w.block, end - i0);
        value_vectors_load(w, i0, nb);
        std::fill(w.states.begin(), w.states.end(), NeuronState{});
        for (int64_t r0 = 0; r0 < w.vocab; r0 += w.tile) {
            const int64_t vt = std::min(w.tile, w.vocab - r0);
            logits_tile(w, nb, r0, vt);
            logits_fold(w, i0 - begin, nb, r0, vt, out);
        }
        block_finish(w, i0 - begin, nb, o.keep_sem, out);
        if (progress) progress(nb);
    }
    w.down.release();
    return out;
}

LayerProjection project_layer(const model::Checkpoint& ck, int64_t layer, const ProjectionOptions& o,
                              const std::function<void(int64_t)>& progress) {
    return project_neurons(ck, layer, 0, -1, o, progress);
}

std::vector<std::pair<int32_t, float>> bottom_tokens(const model::Checkpoint& ck, int64_t layer, int64_t index, int k,
                                                      const ProjectionOptions& o) {
    const model::LlamaConfig& c = ck.config();
    if (layer < 0 || layer >= c.n_layers || index < 0 || index >= c.d_ff)
        fail("bottom tokens: neuron ", layer, ":", index, " is not in ", ck.dir());
    const int64_t d = c.d_model;
    std::vector<float> v(d), norm(d), row(d);
    ck.layer(layer, model::LayerWeight::down_proj).column_to_f32(index, v.data());
    if (o.final_norm) {
        ck.final_norm().column_to_f32(0, norm.data());
        model::rms_norm(v.data(), 1, d, norm.data(), c.rms_norm_eps, v.data());
    }
    const model::WeightView& w_out = o.unembed == Unembed::lm_head ? ck.lm_head() : ck.embed_tokens();
    std::vector<std::pair<int32_t, float>> z(w_out.rows());
    for (int64_t t = 0; t < w_out.rows(); ++t) {
        w_out.row_to_f32(t, row.data());
        double sum = 0;
        for (int64_t i = 0; i < d; ++i) sum += double(row[i]) * v[i];
        z[t] = {static_cast<int32_t>(t), static_cast<float>(sum)};
    }
    const size_t n = std::min<size_t>(std::max(k, 0), z.size());
    std::partial_sort(z.begin(), z.begin() + n, z.end(), [](const auto& a, const auto& b) { return a.second != b.second ? a.second < b.second : a.first < b.first; });
    z.resize(n);
    return z;
}

}  // namespace interp
