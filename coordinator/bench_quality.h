#pragma once
#include <CLI/CLI.hpp>

namespace tessera {

// `tessera bench quality`: image quality of LOD selection against full detail, frame by frame
// along the walkthrough, at several triangle budgets N: PSNR and SSIM (mean and worst), the
// selection's projected error, and a side-by-side picture of each budget's worst frame.
// Prints the Markdown table for docs/RESULTS.md.
void addBenchQualityCommand(CLI::App& bench);

}  // namespace tessera
