// Opens a checkpoint folder as every command does and reads the last row and column of each
// weight, so that AddressSanitizer sees any view the loader's shape checks let past the file.
#pragma once

#include <algorithm>
#include <string>
#include <vector>

#include "model/checkpoint.h"

namespace fuzz {

inline void open_checkpoint(const std::string& dir) {
    interp::Checkpoint ck(dir);
    std::vector<float> buffer;
    for (const interp::WeightView* w : ck.weights()) {
        if (w->numel() == 0) continue;
        buffer.resize(std::max(w->rows(), w->cols()));
        w->row_to_f32(w->rows() - 1, buffer.data());
        if (w->shape.size() == 2) w->column_to_f32(w->cols() - 1, buffer.data());
    }
    (void)ck.fingerprint();
}

}  // namespace fuzz
