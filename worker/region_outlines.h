#pragma once
// --region-outlines: each worker's balanced region drawn over the tiles, so that a saved
// frame shows how the balancer cut the screen.

#include <span>

#include "scene/screen_rect.h"
#include "util/image.h"

namespace tessera {

// The colour region w's border is drawn in (RGBA8, R in the low byte).
uint32_t regionOutlineColor(uint32_t worker);

// Draws the 2-pixel border of every region (full-screen coordinates) into `tile`, an image
// covering `tile_rect` of the screen; borders outside the tile are clipped away.
void drawRegionOutlines(ImageRgba8& tile, const PixelRect& tile_rect, std::span<const PixelRect> regions);

}  // namespace tessera
