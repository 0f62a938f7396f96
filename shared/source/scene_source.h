#pragma once
// Loads the scene a spec names (source/scene_spec.h): generates the plant or the ground, or
// reads the file with its format's loader. Nothing is cached or preprocessed here
// (source/cached_scene.h does that). Bad files throw InputError.

#include <string_view>

#include "scene/scene.h"
#include "source/scene_spec.h"

namespace tessera {

Scene loadScene(const SceneSpec& spec);
// parseSceneSpec, then the same.
Scene loadScene(std::string_view spec);

}  // namespace tessera
