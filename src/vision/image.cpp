#include "src/vision/image.h"

#include <algorithm>
#include <cmath>

#include "src/core/error.h"

namespace interp::vision {

namespace {

// Pillow's bicubic kernel (a = −0.5), support 2.
double bicubic(double x) {
    constexpr double a = -0.5;
    x = std::fabs(x);
    if (x < 1.0) return ((a + 2.0) * x - (a + 3.0)) * x * x + 1.0;
    if (x < 2.0) return (((x - 5.0) * x + 8.0) * x - 4.0) * a;
    return 0.0;
}

constexpr int kPrecisionBits = 32 - 8 - 2;

// One pass's filter for `in` samples to `out`: per output sample the first input sample it reads
// and its fixed-point weights (Pillow's precompute_coeffs and normalize_coeffs_8bpc).
struct Coefficients {
    int64_t ksize = 0;
    std::vector<int64_t> first, count;
    std::vector<int32_t> weights;  // out × ksize
};

Coefficients coefficients(int64_t in, int64_t out) {
    const double scale = static_cast<double>(in) / static_cast<double>(out);
    const double filterscale = std::max(scale, 1.0), support = 2.0 * filterscale;
    Coefficients c;
    c.ksize = static_cast<int64_t>(std::ceil(support)) * 2 + 1;
    c.first.resize(out);
    c.count.resize(out);
    c.weights.assign(out * c.ksize, 0);
    std::vector<double> k(c.ksize);
    for (int64_t o = 0; o < out; ++o) {
        const double center = (static_cast<double>(o) + 0.5) * scale;
        const int64_t lo = std::max<int64_t>(0, static_cast<int64_t>(center - support + 0.5));
        const int64_t hi = std::min<int64_t>(in, static_cast<int64_t>(center + support + 0.5));
        double sum = 0.0;
        for (int64_t i = lo; i < hi; ++i) sum += (k[i - lo] = bicubic((static_cast<double>(i) - center + 0.5) / filterscale));
        for (int64_t i = lo; i < hi; ++i) {
            const double w = sum != 0.0 ? k[i - lo] / sum : k[i - lo];
            c.weights[o * c.ksize + (i - lo)] = static_cast<int32_t>(w < 0 ? -0.5 + w * (1 << kPrecisionBits) : 0.5 + w * (1 << kPrecisionBits));
        }
        c.first[o] = lo;
        c.count[o] = hi - lo;
    }
    return c;
}

uint8_t clip8(int64_t v) {
    v >>= kPrecisionBits;
    return static_cast<uint8_t>(std::clamp<int64_t>(v, 0, 255));
}

// Resamples along one axis: `lines` lines of `in` pixels, a pixel `step` bytes from the next
// along the axis and a line `line_step` from the next, into `out`'s layout likewise.
void resample(const uint8_t* src, int64_t src_pixel, int64_t src_line, uint8_t* dst, int64_t dst_pixel, int64_t dst_line,
              int64_t lines, const Coefficients& c, int64_t out) {
    for (int64_t l = 0; l < lines; ++l)
        for (int64_t o = 0; o < out; ++o) {
            const int32_t* w = c.weights.data() + o * c.ksize;
            for (int ch = 0; ch < 3; ++ch) {
                int64_t acc = int64_t{1} << (kPrecisionBits - 1);
                const uint8_t* s = src + l * src_line + c.first[o] * src_pixel + ch;
                for (int64_t i = 0; i < c.count[o]; ++i) acc += static_cast<int64_t>(s[i * src_pixel]) * w[i];
                dst[l * dst_line + o * dst_pixel + ch] = clip8(acc);
            }
        }
}

}  // namespace

RgbImage resize_bicubic(const RgbImage& image, int width, int height) {
    if (width < 1 || height < 1 || image.width < 1 || image.height < 1) fail("resize: empty image");
    RgbImage current = image;
    // Horizontal first, then vertical, as Pillow (which runs the first pass over only the rows the
    // second reads: the same values).
    if (width != current.width) {
        const Coefficients c = coefficients(current.width, width);
        RgbImage next{width, current.height, std::vector<uint8_t>(static_cast<size_t>(width * current.height * 3))};
        resample(current.rgb.data(), 3, current.width * 3, next.rgb.data(), 3, width * 3, current.height, c, width);
        current = std::move(next);
    }
    if (height != current.height) {
        const Coefficients c = coefficients(current.height, height);
        RgbImage next{current.width, height, std::vector<uint8_t>(static_cast<size_t>(current.width * height * 3))};
        resample(current.rgb.data(), current.width * 3, 3, next.rgb.data(), current.width * 3, 3, current.width, c, height);
        current = std::move(next);
    }
    return current;
}

RgbImage center_crop(const RgbImage& image, double area) {
    if (!(area > 0 && area <= 1)) fail("center crop: area ", area, " is not in (0, 1]");
    const int64_t W = image.width, H = image.height;
    const double side = std::sqrt(area), offset = (1 - side) / 2;
    // Where each of an axis's n output samples reads: in = y1 (n − 1) + i (y2 − y1)(n − 1)/(n − 1)
    // with the box [offset, offset + side] and as many samples out as in.
    auto positions = [&](int64_t n) {
        std::vector<double> at(n);
        for (int64_t i = 0; i < n; ++i) at[i] = offset * static_cast<double>(n - 1) + static_cast<double>(i) * side;
        return at;
    };
    const std::vector<double> ys = positions(H), xs = positions(W);
    RgbImage out{image.width, image.height, std::vector<uint8_t>(image.rgb.size())};
    auto at = [&](int64_t y, int64_t x, int c) { return static_cast<float>(image.rgb[(y * W + x) * 3 + c]) * (1.0f / 255.0f); };
    for (int64_t y = 0; y < H; ++y) {
        const int64_t top = static_cast<int64_t>(std::floor(ys[y])), bottom = std::min<int64_t>(H - 1, static_cast<int64_t>(std::ceil(ys[y])));
        const float dy = static_cast<float>(ys[y] - static_cast<double>(top));
        for (int64_t x = 0; x < W; ++x) {
            const int64_t left = static_cast<int64_t>(std::floor(xs[x])), right = std::min<int64_t>(W - 1, static_cast<int64_t>(std::ceil(xs[x])));
            const float dx = static_cast<float>(xs[x] - static_cast<double>(left));
            for (int c = 0; c < 3; ++c) {
                const float t = at(top, left, c) + (at(top, right, c) - at(top, left, c)) * dx;
                const float b = at(bottom, left, c) + (at(bottom, right, c) - at(bottom, left, c)) * dx;
                const float v = std::clamp(t + (b - t) * dy, 0.0f, 1.0f);
                out.rgb[(y * W + x) * 3 + c] = static_cast<uint8_t>(v * 255.5f);
            }
        }
    }
    return out;
}

std::vector<float> openvla_pixels(const RgbImage& image) {
    const double mean[6] = {0.485, 0.456, 0.406, 0.5, 0.5, 0.5}, stdev[6] = {0.229, 0.224, 0.225, 0.5, 0.5, 0.5};
    const int64_t plane = image.width * image.height;
    std::vector<float> out(6 * plane);
    for (int c = 0; c < 6; ++c)
        for (int64_t i = 0; i < plane; ++i)
            out[c * plane + i] = static_cast<float>((image.rgb[i * 3 + c % 3] / 255.0 - mean[c]) / stdev[c]);
    return out;
}

std::vector<float> openvla_preprocess(const RgbImage& image, int64_t side) {
    return openvla_pixels(image.width == side && image.height == side ? image : resize_bicubic(image, static_cast<int>(side), static_cast<int>(side)));
}

}  // namespace interp::vision
