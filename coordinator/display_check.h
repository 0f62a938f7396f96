#pragma once
// Window mode's check before any process starts: can the coordinator's machine reach every X
// display the wall's windows go to?

#include "wall/wall_layout.h"

namespace tessera {

// Connects to every distinct display of the wall's windows (an empty name: $DISPLAY) and
// disconnects; throws InputError naming the first that cannot be reached.
void checkDisplaysReachable(const WallLayout& wall);

}  // namespace tessera
