#pragma once
#include <CLI/CLI.hpp>

namespace tessera {

// `tessera render`: renders one frame of a scene to a PNG.
void addRenderCommand(CLI::App& app);

}  // namespace tessera
