#include "util/image.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <vector>

#include <stb_image.h>
#include <stb_image_write.h>

#include "util/error.h"

namespace tessera {

void writePng(const std::filesystem::path& path, const ImageRgba8& image)
{
    int ok = stbi_write_png(path.c_str(), int(image.width), int(image.height), 4, image.pixels.data(),
                            int(image.width * 4));
    if (!ok) failInput("{}: cannot write PNG", path.string());
}

ImageRgba8 readPng(const std::filesystem::path& path)
{
    int w = 0, h = 0, channels = 0;
    uint8_t* data = stbi_load(path.c_str(), &w, &h, &channels, 4);
    if (!data) failInput("{}: cannot read PNG ({})", path.string(), stbi_failure_reason());
    ImageRgba8 image{uint32_t(w), uint32_t(h)};
    std::memcpy(image.pixels.data(), data, image.pixels.size());
    stbi_image_free(data);
    return image;
}

ImageRgba8 crop(const ImageRgba8& image, uint32_t x, uint32_t y, uint32_t w, uint32_t h)
{
    assert(x + w <= image.width && y + h <= image.height);
    ImageRgba8 out(w, h);
    for (uint32_t r = 0; r < h; ++r) std::memcpy(out.row(r), image.row(y + r) + size_t(x) * 4, size_t(w) * 4);
    return out;
}

void paste(ImageRgba8& image, const ImageRgba8& piece, uint32_t x, uint32_t y)
{
    assert(x + piece.width <= image.width && y + piece.height <= image.height);
    for (uint32_t r = 0; r < piece.height; ++r)
        std::memcpy(image.row(y + r) + size_t(x) * 4, piece.row(r), size_t(piece.width) * 4);
}

ImageRgba8 firstSamples(const ImageRgba8& image, uint32_t factor)
{
    assert(factor >= 1 && image.width % factor == 0 && image.height % factor == 0);
    ImageRgba8 out(image.width / factor, image.height / factor);
    for (uint32_t y = 0; y < out.height; ++y) {
        const uint8_t* in = image.row(y * factor);
        uint8_t* row = out.row(y);
        for (uint32_t x = 0; x < out.width; ++x) std::copy_n(in + size_t(x) * factor * 4, 4, row + size_t(x) * 4);
    }
    return out;
}

ImageRgba8 boxDownsample(const ImageRgba8& image, uint32_t factor)
{
    assert(factor >= 1 && image.width % factor == 0 && image.height % factor == 0);
    ImageRgba8 out(image.width / factor, image.height / factor);
    const uint32_t samples = factor * factor;
    std::vector<uint32_t> sums(size_t(out.width) * 4);
    for (uint32_t y = 0; y < out.height; ++y) {
        std::fill(sums.begin(), sums.end(), 0u);
        for (uint32_t sy = 0; sy < factor; ++sy) {
            const uint8_t* in = image.row(y * factor + sy);
            for (uint32_t x = 0; x < image.width; ++x)
                for (uint32_t c = 0; c < 4; ++c) sums[size_t(x / factor) * 4 + c] += in[size_t(x) * 4 + c];
        }
        uint8_t* row = out.row(y);
        for (size_t i = 0; i < sums.size(); ++i) row[i] = uint8_t((sums[i] + samples / 2) / samples);
    }
    return out;
}

ImageDifference compareImages(const ImageRgba8& a, const ImageRgba8& b, uint32_t threshold)
{
    assert(a.width == b.width && a.height == b.height);
    ImageDifference diff;
    uint64_t sum = 0;
    size_t pixel_count = size_t(a.width) * a.height;
    for (size_t p = 0; p < pixel_count; ++p) {
        bool differs = false;
        for (int c = 0; c < 3; ++c) {
            uint32_t d = uint32_t(std::abs(int(a.pixels[p * 4 + c]) - int(b.pixels[p * 4 + c])));
            sum += d;
            diff.max_channel_delta = std::max(diff.max_channel_delta, d);
            differs |= d > threshold;
        }
        diff.differing_pixels += differs;
    }
    diff.mean_abs_delta = pixel_count ? double(sum) / double(pixel_count * 3) : 0.0;
    return diff;
}

double psnr(const ImageRgba8& image, const ImageRgba8& reference)
{
    assert(image.width == reference.width && image.height == reference.height);
    uint64_t squared = 0;
    size_t pixel_count = size_t(image.width) * image.height;
    for (size_t p = 0; p < pixel_count; ++p)
        for (int c = 0; c < 3; ++c) {
            int d = int(image.pixels[p * 4 + c]) - int(reference.pixels[p * 4 + c]);
            squared += uint64_t(d * d);
        }
    if (squared == 0 || pixel_count == 0) return std::numeric_limits<double>::infinity();
    double mse = double(squared) / double(pixel_count * 3);
    return 10.0 * std::log10(255.0 * 255.0 / mse);
}

namespace {

std::vector<float> lumaOf(const ImageRgba8& image)
{
    std::vector<float> y(size_t(image.width) * image.height);
    for (size_t p = 0; p < y.size(); ++p)
        y[p] = 0.299f * image.pixels[p * 4] + 0.587f * image.pixels[p * 4 + 1] + 0.114f * image.pixels[p * 4 + 2];
    return y;
}

// The 11x11 Gaussian filter, separable, "valid" part only: (w - 10) x (h - 10) results.
std::vector<float> gaussianValid(const std::vector<float>& in, uint32_t w, uint32_t h)
{
    constexpr int kRadius = 5;
    float kernel[2 * kRadius + 1], sum = 0.0f;
    for (int i = -kRadius; i <= kRadius; ++i) sum += kernel[i + kRadius] = std::exp(-float(i * i) / (2.0f * 1.5f * 1.5f));
    for (float& k : kernel) k /= sum;
    uint32_t ow = w - 2 * kRadius, oh = h - 2 * kRadius;
    std::vector<float> rows(size_t(ow) * h), out(size_t(ow) * oh);
    for (uint32_t y = 0; y < h; ++y)
        for (uint32_t x = 0; x < ow; ++x) {
            float a = 0.0f;
            for (int k = 0; k <= 2 * kRadius; ++k) a += kernel[k] * in[size_t(y) * w + x + k];
            rows[size_t(y) * ow + x] = a;
        }
    for (uint32_t y = 0; y < oh; ++y)
        for (uint32_t x = 0; x < ow; ++x) {
            float a = 0.0f;
            for (int k = 0; k <= 2 * kRadius; ++k) a += kernel[k] * rows[size_t(y + k) * ow + x];
            out[size_t(y) * ow + x] = a;
        }
    return out;
}

}  // namespace

double ssim(const ImageRgba8& image, const ImageRgba8& reference)
{
    assert(image.width == reference.width && image.height == reference.height);
    const uint32_t w = image.width, h = image.height;
    if (w < 11 || h < 11) return compareImages(image, reference).differing_pixels == 0 ? 1.0 : 0.0;
    std::vector<float> a = lumaOf(image), b = lumaOf(reference), aa(a.size()), bb(a.size()), ab(a.size());
    for (size_t p = 0; p < a.size(); ++p) {
        aa[p] = a[p] * a[p];
        bb[p] = b[p] * b[p];
        ab[p] = a[p] * b[p];
    }
    std::vector<float> ma = gaussianValid(a, w, h), mb = gaussianValid(b, w, h), saa = gaussianValid(aa, w, h),
                       sbb = gaussianValid(bb, w, h), sab = gaussianValid(ab, w, h);
    const double c1 = (0.01 * 255) * (0.01 * 255), c2 = (0.03 * 255) * (0.03 * 255);
    double sum = 0.0;
    for (size_t p = 0; p < ma.size(); ++p) {
        double mx = ma[p], my = mb[p];
        double vx = saa[p] - mx * mx, vy = sbb[p] - my * my, cov = sab[p] - mx * my;
        sum += ((2 * mx * my + c1) * (2 * cov + c2)) / ((mx * mx + my * my + c1) * (vx + vy + c2));
    }
    return sum / double(ma.size());
}

}  // namespace tessera
