#pragma once
// A 5x7 bitmap font and rectangles, for text drawn into images (the statistics overlay):
// no font files, the same pixels on every machine.

#include <cstdint>
#include <string_view>

#include "util/image.h"

namespace tessera {

inline constexpr uint32_t kGlyphColumns = 5;
inline constexpr uint32_t kGlyphRows = 7;
inline constexpr uint32_t kGlyphAdvance = 6;  // columns from one character to the next

// Blends `rgba` (R in the low byte; its alpha byte unused) over the rectangle with opacity
// alpha / 255; the part outside the image is clipped away.
void fillRect(ImageRgba8& image, int32_t x, int32_t y, int32_t width, int32_t height, uint32_t rgba, uint32_t alpha);

// Draws `text` with its top-left corner at (x, y), each font pixel `scale` pixels a side,
// clipped to the image; returns the x after the last character.
int32_t drawText(ImageRgba8& image, int32_t x, int32_t y, std::string_view text, uint32_t scale, uint32_t rgba);

}  // namespace tessera
