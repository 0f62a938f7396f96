#pragma once
// The built-in ground (scene spec ground:SIZE): a flat square of SIZE x SIZE metres at y = 0,
// laid as 10-metre tiles of two shades so that a crowd standing on it (crowd/crowd_placement.h)
// shows its scale and its motion. Each tile is an object (the balancer has something to weigh
// besides the crowd), all of them instances of one mesh.

#include <cstdint>

#include "scene/scene.h"

namespace tessera {

inline constexpr float kGroundTile = 10.0f;
inline constexpr float kMaxGroundSize = 100'000.0f;

// SIZE in [kGroundTile, kMaxGroundSize] metres, rounded to whole tiles.
Scene makeGround(float size);

}  // namespace tessera
