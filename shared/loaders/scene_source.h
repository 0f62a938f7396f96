#pragma once
// Turns what the user names on the command line into a Scene.
//
//   plant                 the built-in plant at its default size
//   plant:SIZE[:SEED]     the built-in plant with SIZE triangles (500K, 2M, 200M, 1500000)
//   FILE.gltf|.glb|.ply   a file
//
// Bad specs and bad files throw InputError.

#include <cstdint>
#include <string>

#include "scene/replicate.h"
#include "scene/scene.h"

namespace tessera {

Scene loadScene(const std::string& spec);

}  // namespace tessera
