#pragma once
#include <CLI/CLI.hpp>

namespace tessera {

// `tessera prep SCENE [-o CACHE]`: loads SCENE, preprocesses it (LOD) and writes its cache
// (cache/scene_cache.h) to CACHE, or where render and info look for it.
void addPrepCommand(CLI::App& app);

}  // namespace tessera
