#pragma once
// The content hash of a scene's input: what a cache of it is found by (source/cached_scene.h).

#include <cstdint>

#include "source/scene_spec.h"

namespace tessera {

// The hash of what `spec` names, mixed with the cache format, plant generator and LOD
// preprocessing versions. For a file: XXH3 of its bytes and, for glTF, of every external
// buffer it references (by uri, resolved as the loader does; a missing one hashes as missing).
// For a plant or a ground: its canonical spec (plant:TRIANGLES:SEED). Reads the whole file;
// throws InputError when it cannot.
uint64_t sceneInputHash(const SceneSpec& spec);

}  // namespace tessera
