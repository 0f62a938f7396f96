#include "wall/tile_owners.h"

#include <cassert>
#include <cstdlib>
#include <tuple>

namespace tessera {

std::vector<uint32_t> assignTiles(const WallLayout& wall, uint64_t live)
{
    const uint32_t tiles = wall.tiles();
    assert(live != 0 && tiles <= 64);
    auto is_live = [&](uint32_t r) { return ((live >> r) & 1u) != 0; };
    std::vector<uint32_t> owner(tiles), load(tiles, 0);
    for (uint32_t t = 0; t < tiles; ++t)
        if (is_live(t)) {
            owner[t] = t;
            ++load[t];
        }
    for (uint32_t t = 0; t < tiles; ++t) {
        if (is_live(t)) continue;
        uint32_t best = tiles;
        std::tuple<uint32_t, int64_t, uint32_t> best_key{};
        for (uint32_t r = 0; r < tiles; ++r) {
            if (!is_live(r)) continue;
            int64_t distance = std::llabs(int64_t(wall.tileColumn(r)) - int64_t(wall.tileColumn(t))) +
                               std::llabs(int64_t(wall.tileRow(r)) - int64_t(wall.tileRow(t)));
            std::tuple<uint32_t, int64_t, uint32_t> key{load[r], distance, r};
            if (best == tiles || key < best_key) {
                best = r;
                best_key = key;
            }
        }
        owner[t] = best;
        ++load[best];
    }
    return owner;
}

}  // namespace tessera
