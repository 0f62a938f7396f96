#pragma once
// Writes a scene as glTF 2.0 (.glb binary, or .gltf with the buffer in a .bin beside it).
// Each Mesh becomes one glTF mesh, each Object one root node with its matrix, so instancing
// survives a round trip through loadGltf. Used to hand the built-in plant to other viewers
// and to measure loading speed on large files.

#include <filesystem>

#include "scene/scene.h"

namespace tessera {

// Throws InputError when the file cannot be written or the scene is beyond glTF's 4 GiB
// buffer limit.
void writeGltf(const SceneView& scene, const std::filesystem::path& path);

}  // namespace tessera
