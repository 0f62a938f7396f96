#pragma once
#include <CLI/CLI.hpp>

namespace tessera {

// `tessera export SCENE -o FILE.glb|FILE.gltf`: writes any scene (the plant included) as glTF.
void addExportCommand(CLI::App& app);

}  // namespace tessera
