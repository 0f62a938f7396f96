#pragma once
// Internal to the plant generator: a process unit's steel structure. Columns, beams, grating
// floors, railings, bracing and a stair tower, in whole 6 m bays, with drums on its floors.

#include <vector>

#include "plant/pipe_routing.h"
#include "plant/unit_parts.h"

namespace tessera::plant {

struct Structure {
    int x0 = 0, z0 = 0;  // south-west corner, grid
    int nx = 3, nz = 2, floors = 3;
};

// Columns on footings, one piece per storey, and X bracing in the end frames.
void buildFrame(Unit& u, const Structure& s);

// Beams, grating and edge railings of one floor (1 is the first above grade).
void buildFloor(Unit& u, const Structure& s, int floor);

// Two flights and a landing per storey along the south face, outside the structure.
void buildStairTower(Unit& u, const Structure& s);

// Drums on the floors; those in the bay row next to the rack get nozzles piped to it.
void addStructureEquipment(Unit& u, const Structure& s, std::vector<Nozzle>& nozzles);

}  // namespace tessera::plant
