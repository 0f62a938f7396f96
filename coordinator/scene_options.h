#pragma once
// The scene options every command shares: which scene, how it is cached, and how many copies
// of it.

#include <cstdint>
#include <string>

#include <CLI/CLI.hpp>

#include "source/cached_scene.h"
#include "scene/scene.h"

namespace tessera {

struct SceneOptions {
    std::string spec = "plant";
    std::string replicate = "1x1";
    std::string cache_dir;  // --cache DIR; empty: defaultSceneCacheDir()
    bool no_cache = false;  // --no-cache
    bool preprocess = true; // false: the scene as loaded, no LOD and no cache (export)
    // A cache's geometry mapped rather than read, for a command that copies it into shared
    // memory once and needs no copy of its own (render).
    bool map_geometry = false;
};

// Adds --replicate to `command` (the scene itself is a positional or --scene, per command).
void addReplicateOption(CLI::App& command, SceneOptions& options);

// Adds --cache DIR and --no-cache.
void addCacheOptions(CLI::App& command, SceneOptions& options);

// Loads the scene (from, or into, its cache), replicates it and logs; throws InputError on
// bad input. The cache holds the scene before replication.
PreparedScene prepareSceneFromOptions(const SceneOptions& options);
Scene loadSceneFromOptions(const SceneOptions& options);

}  // namespace tessera
