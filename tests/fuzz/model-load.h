// Opens a checkpoint folder as every command does and reads the last row and column of each
// weight, so that AddressSanitizer sees any view the loader's shape checks let past the file.
#pragma once

#include <algorithm>
#include <string>
#include <vector>

#include "fuzz-files.h"
#include "src/core/error.h"
#include "src/model/checkpoint.h"

namespace fuzz {

inline void open_checkpoint(const std::string& dir) {
    interp::model::Checkpoint ck(dir);
    std::vector<float> buffer;
    for (const interp::model::WeightView* w : ck.weights()) {
        if (w->numel() == 0) continue;
        buffer.resize(std::max(w->rows(), w->cols()));
        w->row_to_f32(w->rows() - 1, buffer.data());
        if (w->shape.size() == 2) w->column_to_f32(w->cols() - 1, buffer.data());
    }
    (void)ck.fingerprint();
}

// Writes the fuzzed bytes as `file` of the model folder `dir` and opens it; interp::Error is a
// clean refusal, anything else escapes and fails the run.
inline void open_with_file(const std::filesystem::path& dir, const char* file, const uint8_t* data, size_t size) {
    write_file(dir / file, data, size);
    try {
        open_checkpoint(dir.string());
    } catch (const interp::Error&) {
    }
}

}  // namespace fuzz
