// RMSNorm as Hugging Face's LlamaRMSNorm computes it: y = x / sqrt(mean(x^2) + eps) * w, row by
// row, the mean of squares accumulated in double. The one copy that the forward pass
// (model/engine.h) and the vocabulary projection's optional final norm (interp/projection.h) use.
#pragma once

#include <cstdint>

namespace interp::model {

// `rows` rows of `d` values from x into y (y may be x); `weight` has d values.
void rms_norm(const float* x, int64_t rows, int64_t d, const float* weight, double eps, float* y);

}  // namespace interp::model
