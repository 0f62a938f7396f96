#pragma once
// The built-in procedural scene: a power-plant-like CAD environment (pipes, elbows, flanges,
// tanks, beams and columns, stairs, valves, railings) laid out as process units on a site.
// Deterministic from a seed; scales from 1M to 200M+ triangles with one parameter. Parts are
// meshes of a few hundred to tens of thousands of triangles; identical parts (same kind and
// quantised dimensions) share one mesh, as CAD assemblies do.
//
// World space is Y-up, metres.

#include <cstdint>

#include "scene/scene.h"

namespace tessera {

inline constexpr uint64_t kDefaultPlantTriangles = 100'000'000;
// Bump whenever generatePlant's output for some PlantParams changes: preprocessed-scene
// caches of plants are keyed by it (cache/scene_cache.h).
inline constexpr uint32_t kPlantGeneratorVersion = 1;

struct PlantParams {
    uint64_t triangles = kDefaultPlantTriangles;  // target; the result has at least this many
                                                  // and at most 10% more
    uint64_t seed = 1;
};

Scene generatePlant(const PlantParams& params);

}  // namespace tessera
