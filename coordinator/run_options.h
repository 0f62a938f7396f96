#pragma once
// Every run of a wall, whichever command asks for it (render, bench wall, bench lod), is
// checked here, once, before any process starts: one line and exit code 2 for anything wrong.

#include <string>
#include <vector>

#include "wall_run.h"

namespace tessera {

// Throws InputError (one line, naming the option) when `run` cannot be run as asked.
void validateWallRun(const WallRunOptions& run);

// A headless run of `frames` frames on `layout` that saves no images (benchmarks, studies);
// the caller sets the rest and validates it.
WallRunOptions headlessRun(const WallLayout& layout, uint64_t frames, const std::string& out_dir);

// "RxC" (rows x columns) or a wall file; `tile` ("WxH", or empty for the default screen of
// 1920x1080 shared among the tiles) applies to RxC only. `workers` (0: from the wall) must match.
WallLayout wallFromOptions(const std::string& wall, const std::string& tile, uint32_t workers);

// The squarest wall of `workers` tiles sharing a `screen` ("WxH").
WallLayout wallForScreen(uint32_t workers, const std::string& screen, const char* option);

// "I,J,..." -> one device index per worker (one index: all workers); empty: automatic.
std::vector<uint32_t> parseDevices(const std::string& text, uint32_t workers);

// A number of seconds given on the command line, as milliseconds; InputError outside [lo, hi].
std::chrono::milliseconds secondsOption(double seconds, const char* option, double lo, double hi);

}  // namespace tessera
