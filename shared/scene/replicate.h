#pragma once

#include <cstdint>

#include "scene/scene.h"

namespace tessera {

// Replaces the scene by a rows x cols array of copies on the ground (X-Z) plane, like the
// dissertation's arrays of Power Plant copies; meshes are shared, only objects are copied, and
// the block's object hierarchy (built here if the scene has none) serves every copy through
// its offset (scene/object_hierarchy.h).
// Throws InputError for zero rows or columns or an absurd object count.
void replicateScene(Scene& scene, uint32_t rows, uint32_t cols);

}  // namespace tessera
