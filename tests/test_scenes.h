#pragma once
// Small scenes built in code for the render tests.

#include <cstdint>

#include "scene/scene.h"

namespace tessera::test {

// `count` objects (boxes, spheres, thin slabs; several sharing one mesh) placed at random,
// seeded, with rotations, non-uniform scales and mirrored transforms, spread over a region
// about `extent` wide around the origin.
// One two-triangle unit quad drawn three times: as is (red), moved 5 along x (green), and
// scaled by (2, 3, 1) (blue).
Scene threeQuadInstances();

Scene randomScene(uint32_t count, uint64_t seed, float extent = 10.0f);

}  // namespace tessera::test
