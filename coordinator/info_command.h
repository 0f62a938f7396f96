#pragma once
#include <CLI/CLI.hpp>

namespace tessera {

// `tessera info [SPEC|FILE]`: objects, meshes, triangles, vertices, bounds and memory.
void addInfoCommand(CLI::App& app);

}  // namespace tessera
