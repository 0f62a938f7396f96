#include "source/scene_source.h"

#include "cache/scene_cache.h"
#include "loaders/gltf_loader.h"
#include "loaders/ply_loader.h"
#include "scene/ground.h"
#include "util/error.h"

namespace tessera {

Scene loadScene(const SceneSpec& spec)
{
    switch (spec.format) {
    case SceneFormat::Plant: {
        Scene scene = generatePlant(spec.plant);
        scene.name = spec.text;
        return scene;
    }
    case SceneFormat::Ground: {
        Scene scene = makeGround(spec.ground_size);
        scene.name = spec.text;
        return scene;
    }
    case SceneFormat::Gltf: return loadGltf(spec.file);
    case SceneFormat::Ply: return loadPly(spec.file);
    case SceneFormat::Cache: return loadSceneCache(spec.file);
    }
    failInput("{}: unknown scene format", spec.text);
}

Scene loadScene(std::string_view spec) { return loadScene(parseSceneSpec(spec)); }

}  // namespace tessera
