#pragma once
// A whole frame from one renderer, in as many tiles as its device memory needs: what the
// benches compare against full detail.

#include <cstdint>

#include "lod/lod_selection.h"
#include "renderer.h"
#include "util/image.h"

namespace tessera {

// Renders `lod` seen by `camera` on a w x h screen in 1, 4, 16, ... tiles, the fewest that fit.
// Throws InputError when even 256 tiles do not.
ImageRgba8 renderInTiles(Renderer& renderer, const Camera& camera, uint32_t w, uint32_t h, const LodSelection& lod);

}  // namespace tessera
