#pragma once
#include <CLI/CLI.hpp>

namespace tessera {

// `tessera bench lod`: the wall over the walkthrough at several triangle budgets N (frames/s,
// streaming and frame coherence, device memory), image quality against full detail (PSNR) at
// each N, and LOD with balancing against LOD only and balancing only, side by side; prints the
// Markdown tables for docs/RESULTS.md.
void addBenchLodCommand(CLI::App& bench);

}  // namespace tessera
