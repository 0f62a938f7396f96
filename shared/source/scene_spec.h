#pragma once
// What the user names as a scene, parsed once into a typed spec that every later step (the
// loaders, the input hash, the cache policy) takes as it is:
//
//   plant                 the built-in plant at its default size
//   plant:SIZE[:SEED]     the built-in plant with SIZE triangles (500K, 2M, 200M, 1500000)
//   ground[:SIZE]         a flat ground of SIZE x SIZE metres (default 200) for a crowd (scene/ground.h)
//   FILE.gltf|.glb|.ply   a file
//   FILE.tcache           a preprocessed-scene cache (cache/scene_cache.h), recognised by its
//                         magic whatever its name; named directly, a damaged one is an error

#include <filesystem>
#include <string>
#include <string_view>

#include "plant/plant.h"

namespace tessera {

enum class SceneFormat { Plant, Ground, Gltf, Ply, Cache };

struct SceneSpec {
    std::string text;            // as the user wrote it: the scene's name and the subject of its errors
    SceneFormat format = SceneFormat::Plant;
    PlantParams plant;           // for Plant
    float ground_size = 0.0f;    // for Ground, metres
    std::filesystem::path file;  // for the others

    bool isFile() const { return format != SceneFormat::Plant && format != SceneFormat::Ground; }
};

// What `text` names, without loading it; throws InputError for a malformed plant or ground
// spec, a missing file or an unknown format. A file that begins with the cache magic is a
// cache, as is any .tcache file (whose reader then reports a wrong magic).
SceneSpec parseSceneSpec(std::string_view text);

}  // namespace tessera
