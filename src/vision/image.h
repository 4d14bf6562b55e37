// What OpenVLA's image processor does to a picture before the towers see it (its
// "resize-naive" strategy): the RGB image resized to the towers' side with Pillow's antialiased
// bicubic filter, then scaled to [0, 1] and normalised twice, once per tower, into six channels.
//
// The resize is Pillow's (libImaging/Resample.c, Image.resize(BICUBIC)) computed the same way, so
// it gives the same bytes: a separable filter (a = −0.5) whose support widens by the downscale
// factor (the antialiasing), coefficients rounded to 22-bit fixed point, the horizontal pass
// first and rounded to 8 bits, then the vertical pass.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "src/core/png.h"  // RgbImage, png_read_rgb

namespace interp::vision {

// Pillow's Image.resize((width, height), BICUBIC) of an RGB image.
RgbImage resize_bicubic(const RgbImage& image, int width, int height);

// The six normalised channels the towers read (vision/openvla-vision.h), channel-major, from an
// image of side × side: channels 0-2 with ImageNet's mean (0.485, 0.456, 0.406) and std (0.229,
// 0.224, 0.225) for DINOv2, channels 3-5 with mean 0.5 and std 0.5 for SigLIP.
std::vector<float> openvla_pixels(const RgbImage& image);

// An image as OpenVLA's processor hands it to the towers: resized to side × side, normalised.
std::vector<float> openvla_preprocess(const RgbImage& image, int64_t side);

// OpenVLA's LIBERO evaluation crop for models trained with image augmentation (its
// crop_and_resize with crop_scale = area): the central square of sqrt(area) of each side, resized
// back to the image's own size as TensorFlow's crop_and_resize does (bilinear, box corners on the
// first and last samples, in_y = y1 (H − 1) + y (y2 − y1)(H − 1)/(out − 1)), on [0, 1] floats
// (x / 255), then clipped and converted back to bytes as convert_image_dtype does, x · 255.5
// truncated.
RgbImage center_crop(const RgbImage& image, double area);

}  // namespace interp::vision
