// A process unit, south to north: a steel structure with drums on its floors and exchangers
// beside it, a pipe rack the length of the unit, then pumps, a row of vessels, and a row of
// towers or large vessels. The equipment is piped to the rack.

#include "plant/deterministic_fp.h"  // first: see there

#include "plant/process_unit.h"

#include <algorithm>
#include <array>
#include <vector>

#include "plant/pipe_routing.h"
#include "plant/steel_structure.h"

namespace tessera::plant {
namespace {

// Exchangers at grade in the bays beside the structure.
void addGradeExchangers(Unit& u, const Structure& s, int bays, std::vector<Nozzle>& nozzles)
{
    for (int k = 0; k < bays; ++k) {
        if (k * kBay >= s.x0 && k * kBay < s.x0 + s.nx * kBay) continue;
        for (int j = 0; j < s.nz; ++j) {
            if (!u.rng.chance(0.5)) continue;
            int radius = u.rng.range(2, 4), length = u.rng.range(16, 20);
            Grid base(k * kBay + 12, 0, s.z0 + kBay * j + 12);
            int top = addDrum(u, base, radius, length, true);
            Nozzle n;
            n.point = {base.x + length / 4 * (u.rng.chance(0.5) ? 1 : -1), top, base.z};
            n.dir = {0, 1, 0};
            n.pipe_class = u.rng.range(0, 2);
            nozzles.push_back(n);
        }
    }
}

// Row 1 north of the rack: vessels with pumps in front of them, the pumps' discharge to the rack.
// Returns the highest vessel top (grid), which row 2's pipes must clear.
int addVesselRow(Unit& u, int bays, int pump_z, int row_z, std::vector<Nozzle>& nozzles, std::vector<PipeRun>& runs)
{
    int highest = 0;
    for (int k = 0; k < bays; ++k) {
        if (!u.rng.chance(0.65)) continue;
        int x = k * kBay + 12, radius = u.rng.pick(std::array<int, 4>{4, 6, 8, 10}), height = 4 * u.rng.range(3, 8);
        int top = addVessel(u, {x, 0, row_z}, radius, height, Roof::Dome, kVesselWhite);
        highest = std::max(highest, top);
        int pipe_class = u.rng.range(0, 2);
        nozzles.push_back({{x, top, row_z}, {0, 1, 0}, pipe_class});
        if (radius < 6) continue;
        int shell_z = insideShell(row_z, metres(radius), 1.0f, -1);
        Nozzle side{{x - 4, 4 * u.rng.range(1, height / 4 - 1), shell_z}, {0, 0, -1}, u.rng.range(1, 2), false};
        side.out = 4 + kPipeClasses[side.pipe_class].bend;
        nozzles.push_back(side);
        if (!u.rng.chance(0.8)) continue;
        // Suction straight from the shell into the pump; discharge up to the rack.
        int suction_class = u.rng.range(1, 2);
        addPump(u, {x + 4, 0, pump_z}, suction_class);
        Grid start(x + 4, steps(kPumpSuction.y), shell_z);
        runs.push_back(finishRun({start, {x + 4, start.y, pump_z + steps(kPumpSuction.z)}}, suction_class, false, true, u.rng));
        nozzles.push_back({{x + 4, steps(kPumpDischarge.y), pump_z}, {0, 1, 0}, suction_class});
    }
    return highest;
}

// Row 2: columns (towers) with platforms and ladders, or large vessels; piped over row 1.
void addTowerRow(Unit& u, int bays, int row_z, int clear_height, std::vector<Nozzle>& nozzles)
{
    bool towers = u.rng.chance(0.55);
    for (int k = 0; k < bays; k += 2) {
        if (!u.rng.chance(0.8)) continue;
        int x = k * kBay + 12;
        int radius = towers ? u.rng.pick(std::array<int, 4>{6, 8, 10, 12}) : u.rng.pick(std::array<int, 3>{12, 14, 16});
        int height = towers ? 16 * u.rng.range(5, 11) : 8 * u.rng.range(4, 7);
        int top = addVessel(u, {x, 0, row_z}, radius, height, Roof::Dome, towers ? kVesselWhite * 0.95f : kTankWhite);
        addPlatformsAndLadders(u, {x, 0, row_z}, radius, height);
        int min_run = clear_height + 6;
        Nozzle overhead{{x, top, row_z}, {0, 1, 0}, u.rng.range(2, 3)};
        overhead.min_run = min_run;
        nozzles.push_back(overhead);
        for (int side : {-1, 1}) {
            Nozzle n{{x + 4 * side, 4 * u.rng.range(2, height / 4 - 2), insideShell(row_z, metres(radius), 1.0f, -1)}, {0, 0, -1}, u.rng.range(1, 2), false};
            n.out = 4 + kPipeClasses[n.pipe_class].bend;
            n.min_run = min_run;
            nozzles.push_back(n);
        }
    }
}

}  // namespace

void buildProcessUnit(Unit& u)
{
    Rng& rng = u.rng;
    int bays = rng.range(7, 11);
    Structure s;
    s.nx = rng.range(2, std::min(5, bays - 2));
    s.nz = rng.range(2, 3);
    s.floors = rng.range(2, 4);
    s.x0 = kBay * rng.range(0, bays - s.nx);
    s.z0 = 12;

    Rack rack;
    rack.x1 = bays * kBay;
    rack.z_centre = s.z0 + s.nz * kBay + 8 + rack.half_width;
    for (int l = 0, n = rng.range(2, 3); l < n; ++l) rack.levels.push_back(22 + 12 * l);  // 5.5, 8.5, 11.5 m
    rack.init();

    // North of the rack: pumps, then vessels of up to 2.5 m radius, then towers of up to 4 m.
    int pump_z = rack.z_centre + rack.half_width + 10;
    int row1_z = pump_z + 3 + 8 + 10, row2_z = row1_z + 10 + 16 + 16;
    u.width = rack.x1;
    u.depth = row2_z + 16 + 16;
    std::vector<Nozzle> north, south;
    std::vector<PipeRun> runs;
    addPad(u);
    buildRack(u, rack);
    buildFrame(u, s);
    for (int f = 1; f <= s.floors; ++f) buildFloor(u, s, f);
    buildStairTower(u, s);
    addStructureEquipment(u, s, south);
    addGradeExchangers(u, s, bays, south);
    int row1_top = addVesselRow(u, bays, pump_z, row1_z, north, runs);
    addTowerRow(u, bays, row2_z, std::max(row1_top, rack.levels.back()), north);

    routeNozzles(u, rack, north, south, runs);
    addThroughLines(rack, rng, runs);
    for (const PipeRun& run : runs) emitPipe(u, run);
    addShoes(u, rack);
}

}  // namespace tessera::plant
