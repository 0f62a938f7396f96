#pragma once
// LOD data built from any collapse forest (collapse_to[v] < v), independently of the
// simplifier: it finds each triangle's vanishing vNum by bisection (degeneracy is monotone as
// vNum falls), orders the triangles by it and derives the LOD steps. Valid LOD arrays for any
// mesh, so the selection, streaming and reformation tests do not depend on simplifier quality.

#include <cstdint>

#include "scene/scene.h"

namespace tessera::test {

// Gives every mesh of `scene` a random collapse forest (seeded) and the LOD arrays it implies;
// the coarsest LOD keeps about `coarsest` of each mesh's vertices (at least 3). Errors are
// made up too: from 0 at full detail, growing linearly to the mesh's diagonal.
void prepareSyntheticLod(Scene& scene, uint64_t seed, float coarsest = 0.1f);

}  // namespace tessera::test
