#pragma once
// Internal to the plant generator: the process unit, most of the site's units.

#include "plant/unit_parts.h"

namespace tessera::plant {

// A process unit: a steel structure south of a pipe rack, vessel and tower rows north of it.
// Sets the footprint (u.width, u.depth) and places everything inside it.
void buildProcessUnit(Unit& u);

}  // namespace tessera::plant
