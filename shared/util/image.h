#pragma once
// RGBA8 images in memory, PNG files, and the comparisons the tests and tools use.

#include <cstdint>
#include <filesystem>
#include <vector>

namespace tessera {

struct ImageRgba8 {
    uint32_t width = 0;
    uint32_t height = 0;
    std::vector<uint8_t> pixels;  // row-major, top row first, 4 bytes a pixel

    ImageRgba8() = default;
    ImageRgba8(uint32_t w, uint32_t h) : width(w), height(h), pixels(size_t(w) * h * 4, 0) {}
    uint8_t* row(uint32_t y) { return pixels.data() + size_t(y) * width * 4; }
    const uint8_t* row(uint32_t y) const { return pixels.data() + size_t(y) * width * 4; }
};

// Writes a PNG; throws InputError naming the path when it cannot be written.
void writePng(const std::filesystem::path& path, const ImageRgba8& image);
// Reads any PNG as RGBA8; throws InputError naming the path when it cannot be read.
ImageRgba8 readPng(const std::filesystem::path& path);

// The w x h rectangle at (x, y) of `image`; the rectangle must lie inside it.
ImageRgba8 crop(const ImageRgba8& image, uint32_t x, uint32_t y, uint32_t w, uint32_t h);
// Copies `piece` into `image` at (x, y); the piece must fit.
void paste(ImageRgba8& image, const ImageRgba8& piece, uint32_t x, uint32_t y);
// Each factor x factor block of `image` averaged into one pixel (a box filter on the stored
// values, every channel, rounded to nearest): a supersampled render seen at the screen's
// resolution. Both sides must be multiples of factor >= 1.
ImageRgba8 boxDownsample(const ImageRgba8& image, uint32_t factor);
// The first sample of every `factor` x `factor` block: the picture `image` downsampled by
// `factor` shows, sampled (factor - 1) / (2 factor) of a pixel up and left of its pixel centres.
ImageRgba8 firstSamples(const ImageRgba8& image, uint32_t factor);

struct ImageDifference {
    uint64_t differing_pixels = 0;   // pixels with any channel differing by more than the threshold
    uint32_t max_channel_delta = 0;
    double mean_abs_delta = 0.0;     // over all channels of all pixels
};
// Compares two images of the same size, RGB only (alpha ignored).
ImageDifference compareImages(const ImageRgba8& a, const ImageRgba8& b, uint32_t threshold = 0);

// Peak signal-to-noise ratio of `image` against `reference` (same size), RGB, in dB;
// infinity for identical images.
double psnr(const ImageRgba8& image, const ImageRgba8& reference);

// Structural similarity of `image` against `reference` (same size), on luma (Rec. 601), with
// the 11x11 Gaussian window (sigma 1.5) and constants of Wang, Bovik, Sheikh and Simoncelli,
// "Image quality assessment: from error visibility to structural similarity" (2004): the mean
// over the pixels whose window lies inside the image. 1 for identical images.
double ssim(const ImageRgba8& image, const ImageRgba8& reference);

}  // namespace tessera
