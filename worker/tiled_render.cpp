#include "tiled_render.h"

#include <algorithm>
#include <vector>

#include "util/error.h"

namespace tessera {

TiledFrame renderInTiles(Renderer& renderer, const Camera& camera, uint32_t w, uint32_t h, const LodSelection& lod)
{
    for (uint32_t n = 1; n <= 16; n *= 2) {
        std::vector<PixelRect> tiles;
        for (uint32_t ty = 0; ty < n; ++ty)
            for (uint32_t tx = 0; tx < n; ++tx)
                tiles.push_back({tx * w / n, ty * h / n, (tx + 1) * w / n - tx * w / n, (ty + 1) * h / n - ty * h / n});
        if (!std::all_of(tiles.begin(), tiles.end(), [&](const PixelRect& t) { return renderer.fits(lod, w, h, t); })) continue;
        TiledFrame frame{ImageRgba8(w, h), uint32_t(tiles.size())};
        for (const PixelRect& t : tiles) {
            paste(frame.image, renderer.render(camera, w, h, t, &lod), t.x, t.y);
            frame.triangles_drawn += renderer.lastStats().triangles_drawn;
            frame.gpu_ms += renderer.lastStats().gpu_ms;
        }
        return frame;
    }
    failDevice("a frame at N={} does not fit the device memory even in 256 tiles", lod.budget);
}

}  // namespace tessera
