#pragma once
// Process-wide set-up every Tessera executable runs first.

#include <string_view>

namespace tessera {

// spdlog to stderr with a short pattern naming the process role ("tessera", "worker 2").
// level: "trace" .. "off"; throws InputError on an unknown name.
void initLogging(std::string_view role, std::string_view level = "info");

// glibc creates and frees per-thread malloc arenas every frame under lavapipe's raster
// threads, turning into thousands of page faults per frame (docs/machine.md). One arena
// and generous trim/mmap thresholds remove them; harmless on a real GPU driver.
// Must run before the Vulkan instance is created.
void tuneMallocForRendering();

}  // namespace tessera
