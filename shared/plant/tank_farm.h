#pragma once
// Internal to the plant generator: the tank farm, the site's other kind of unit.

#include "plant/unit_parts.h"

namespace tessera::plant {

// A tank farm: rows of large tanks (or spheres) inside a bund wall, piped along a sleeper way.
// Sets the footprint (u.width, u.depth) and places everything inside it.
void buildTankFarm(Unit& u);

}  // namespace tessera::plant
