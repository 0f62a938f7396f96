#pragma once
// Wall files (--wall FILE.json): a display wall described declaratively, as Equalizer's
// configuration files do. Examples in launch/walls/.
//
//   {
//     "rows": 2, "columns": 3,        tiles, numbered column-major (wall_layout.h)
//     "tile": [1920, 1080],           pixels of one monitor
//     "bezel": [60, 40],              optional: hidden pixels between columns, between rows
//     "tiles": [                      optional: one entry per tile, in tile order
//       {"display": ":0", "position": [0, 0], "host": "node1"},
//       ...
//     ]
//   }
//
// Without "tiles" every window goes to $DISPLAY at its tile's place on the canvas. With it,
// each tile names its X display ("" for $DISPLAY, ":0", "host:0.1") and its window's
// position on that display's screen, and optionally the machine whose worker drives it (a wall
// across machines: launch/mpi-wall starts tile t's MPI rank there). Everything is checked: unknown fields, counts, sizes,
// negative bezels, tiles that do not match the layout, windows that overlap on one display,
// malformed display names. Whether a display can be reached is checked by the coordinator
// when windows are asked for (coordinator/display_check.h).

#include <filesystem>
#include <string>
#include <string_view>

#include "wall/wall_layout.h"

namespace tessera {

inline constexpr uint32_t kMinTileSide = 16;
inline constexpr uint32_t kMaxTileSide = 65536;

// Parses a wall file's text; throws InputError "NAME: problem" (one line).
WallLayout parseWallFile(std::string_view text, const std::string& name);
WallLayout loadWallFile(const std::filesystem::path& file);

// Whether a machine's name is one mpirun can be given: letters, digits, '.', '-', '_'.
bool validHostName(std::string_view name);

// Whether an X display name is well formed: [host]:display[.screen], or empty.
bool validDisplayName(std::string_view name);

}  // namespace tessera
