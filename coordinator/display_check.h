#pragma once
// Window mode's check before any process starts: can the coordinator's machine reach every X
// display the wall's windows go to?

#include "wall/wall_layout.h"

namespace tessera {

// Connects to every distinct display of the wall's windows on this machine (an empty name:
// $DISPLAY) and disconnects; throws InputError naming the first that cannot be reached. With
// `across_machines` (an MPI wall) a tile the wall file puts on a host is that host's to open.
void checkDisplaysReachable(const WallLayout& wall, bool across_machines);

}  // namespace tessera
