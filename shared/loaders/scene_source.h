#pragma once
// Turns what the user names on the command line into a Scene.
//
//   plant                 the built-in plant at its default size
//   plant:SIZE[:SEED]     the built-in plant with SIZE triangles (500K, 2M, 200M, 1500000)
//   ground[:SIZE]         a flat ground of SIZE x SIZE metres (default 200) for a crowd (scene/ground.h)
//   FILE.gltf|.glb|.ply   a file
//   FILE.tcache           a preprocessed-scene cache (cache/scene_cache.h), recognised by its
//                         magic whatever its name; named directly, a damaged one is an error
//
// Bad specs and bad files throw InputError.

#include <cstdint>
#include <filesystem>
#include <string>

#include "plant/plant.h"
#include "scene/replicate.h"
#include "scene/scene.h"

namespace tessera {

enum class SceneFormat { plant, ground, gltf, ply, cache };

struct SceneSpec {
    SceneFormat format = SceneFormat::plant;
    PlantParams plant;           // for plant
    float ground_size = 0.0f;    // for ground, metres
    std::filesystem::path file;  // for the others
};

// What `spec` names, without loading it; throws InputError as loadScene would for a malformed
// plant spec, a missing file or an unknown format. A file that begins with the cache magic is
// a cache, as is any .tcache file (whose reader then reports a wrong magic).
SceneSpec parseSceneSpec(const std::string& spec);

Scene loadScene(const std::string& spec);

}  // namespace tessera
