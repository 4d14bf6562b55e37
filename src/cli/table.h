// Small helpers for aligned terminal tables: widths count UTF-8 code points, not bytes (token
// pieces carry the 3-byte word marker ▁), and pieces are shown with control bytes escaped.
#pragma once

#include <cstdio>
#include <string>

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

// A token piece for display: newlines, tabs and other control bytes as \n, \t, \xNN.
inline std::string visible_piece(const std::string& piece) { return model::piece_escape_controls(piece); }

}  // namespace interp::cli
