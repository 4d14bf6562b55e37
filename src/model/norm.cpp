#include "src/model/norm.h"

#include <cmath>

namespace interp::model {

void rms_norm(const float* x, int64_t rows, int64_t d, const float* weight, double eps, float* y) {
    for (int64_t t = 0; t < rows; ++t) {
        const float* in = x + t * d;
        float* out = y + t * d;
        double mean_square = 0;
        for (int64_t i = 0; i < d; ++i) mean_square += double(in[i]) * in[i];
        const float scale = static_cast<float>(1.0 / std::sqrt(mean_square / d + eps));
        for (int64_t i = 0; i < d; ++i) out[i] = weight[i] * (in[i] * scale);
    }
}

}  // namespace interp::model
