#pragma once
// --overlay: statistics drawn onto each tile, as Equalizer's statistics overlay: the worker, its
// device, what it drew, and a bar per step of its last complete frame, so that an operator
// standing at the wall sees which worker is slow and why. Off by default; with it off nothing
// touches the pixels.

#include <cstdint>
#include <string_view>

#include "util/image.h"
#include "wall/frame_stats.h"

namespace tessera {

// Draws the overlay into the top-left corner of `tile`. `current` is the frame being shown
// (its number, region and triangles are complete by display time); `last` the worker's last
// complete frame, whose steps the bars show (frame 0 has none: `last` is null).
void drawStatsOverlay(ImageRgba8& tile, uint32_t worker, std::string_view device, const WorkerFrameStats& current,
                      const WorkerFrameStats* last);

}  // namespace tessera
