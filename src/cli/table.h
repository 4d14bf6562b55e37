// Small helpers for aligned terminal tables: widths count UTF-8 code points, not bytes (token
// pieces carry the 3-byte word marker ▁), and pieces are shown with control bytes escaped.
#pragma once

#include <algorithm>
#include <cstdio>
#include <string>
#include <vector>

#include "src/model/tokenizer.h"

namespace interp::cli {

// Code points in a UTF-8 string.
inline size_t display_width(const std::string& s) {
    size_t n = 0;
    for (unsigned char c : s) n += (c & 0xc0) != 0x80;
    return n;
}

// `s` padded with spaces to `width` columns (left-aligned), or cut with "…" when longer.
inline std::string pad(const std::string& s, size_t width) {
    if (display_width(s) <= width) return s + std::string(width - display_width(s), ' ');
    std::string out;
    size_t n = 0;
    for (size_t i = 0; i < s.size(); ++i) {
        const unsigned char c = static_cast<unsigned char>(s[i]);
        if ((c & 0xc0) != 0x80 && ++n == width) break;
        out += s[i];
    }
    return out + "\xe2\x80\xa6";
}

// Rows of cells (the first row the header) printed with each column as wide as its widest cell,
// two spaces apart, after `indent` spaces.
inline void print_aligned(const std::vector<std::vector<std::string>>& rows, size_t indent = 0) {
    std::vector<size_t> widths;
    for (const auto& row : rows)
        for (size_t c = 0; c < row.size(); ++c) {
            if (widths.size() <= c) widths.push_back(0);
            widths[c] = std::max(widths[c], display_width(row[c]));
        }
    for (const auto& row : rows) {
        std::string line(indent, ' ');
        for (size_t c = 0; c < row.size(); ++c) line += (c ? "  " : "") + (c + 1 < row.size() ? pad(row[c], widths[c]) : row[c]);
        std::printf("%s\n", line.c_str());
    }
}

// A token piece for display: newlines, tabs and other control bytes as \n, \t, \xNN.
inline std::string visible_piece(const std::string& piece) { return model::piece_escape_controls(piece); }

}  // namespace interp::cli
