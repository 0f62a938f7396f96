#pragma once
// A whole frame from one renderer, in as many tiles as its device memory needs: the frames
// the render service draws for the benches (wall/render_service.h).

#include <cstdint>

#include "lod/lod_selection.h"
#include "renderer.h"
#include "util/image.h"

namespace tessera {

struct TiledFrame {
    ImageRgba8 image;
    uint32_t tiles = 0;            // 1, 4, 16, ... 256
    uint64_t triangles_drawn = 0;  // summed over the tiles
    double gpu_ms = 0.0;           // the device's timestamps, summed over the tiles
};

// Renders `lod` seen by `camera` on a w x h screen in 1, 4, 16, ... tiles, the fewest that fit.
// Throws DeviceError when even 256 tiles do not.
TiledFrame renderInTiles(Renderer& renderer, const Camera& camera, uint32_t w, uint32_t h, const LodSelection& lod);

}  // namespace tessera
