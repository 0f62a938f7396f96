#pragma once
// The scene options every command shares: which scene, and how many copies of it.

#include <string>

#include <CLI/CLI.hpp>

#include "scene/scene.h"

namespace tessera {

struct SceneOptions {
    std::string spec = "plant";
    std::string replicate = "1x1";
};

// Adds --replicate to `command` (the scene itself is a positional or --scene, per command).
void addReplicateOption(CLI::App& command, SceneOptions& options);

// Loads, replicates and logs the scene; throws InputError on bad input.
Scene loadSceneFromOptions(const SceneOptions& options);

}  // namespace tessera
