#pragma once

#include <cstdint>

#include "scene/scene.h"

namespace tessera {

// Replaces the scene by a rows x cols array of copies on the ground (X-Z) plane, like the
// dissertation's arrays of Power Plant copies; meshes are shared, only objects are copied.
// Throws InputError for zero rows or columns or an absurd object count.
void replicateScene(Scene& scene, uint32_t rows, uint32_t cols);

}  // namespace tessera
