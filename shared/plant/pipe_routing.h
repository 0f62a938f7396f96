#pragma once
// Internal to the plant generator: piping. A rack carries pipes along X in lanes; nozzles on the
// equipment are routed on the grid to free lanes (paired across the rack or out at its ends),
// and the routed runs are placed as spools, elbows and valves.

#include <algorithm>
#include <array>
#include <cstdlib>
#include <vector>

#include <glm/glm.hpp>

#include "plant/part_cache.h"
#include "plant/part_meshes.h"
#include "plant/plant_common.h"
#include "plant/unit_parts.h"

namespace tessera::plant {

struct Interval {
    int lo, hi;
};

// Pipes run along X in lanes (level x slot). Each lane records what occupies it, so that routes
// do not overlap; pipes enter a rack from the side at distinct x positions ("branches").
struct Rack {
    int x0 = 0, x1 = 0;       // extent along X
    int z_centre = 0;
    int half_width = 12;      // columns or sleeper ends at z_centre +- half_width
    std::vector<int> levels;  // pipe axis heights
    int slots = 7;
    int slot_pitch = 3;
    bool steel = true;        // portal frames, or concrete sleepers at grade

    struct Carried {
        int level, slot, lo, hi, pipe_class;
    };
    std::vector<std::vector<Interval>> lanes;
    std::vector<int> branches;
    std::vector<Carried> carried;

    void init() { lanes.assign(levels.size() * static_cast<size_t>(slots), {}); }
    int slotZ(int slot) const { return z_centre + (2 * slot - (slots - 1)) * slot_pitch / 2; }
    int beamTop(int level) const { return levels[level] - 2; }  // pipes sit on 0.5 m shoes
    // Height above its lane at which a pipe crosses over before dropping in.
    static int climb(int pipe_class) { return std::max(4, 2 * kPipeClasses[pipe_class].bend); }

    std::vector<Interval>& lane(int level, int slot) { return lanes[static_cast<size_t>(level * slots + slot)]; }
    bool isFree(int level, int slot, int lo, int hi)
    {
        for (const Interval& i : lane(level, slot))
            if (lo - 2 <= i.hi && i.lo <= hi + 2) return false;
        return true;
    }
    void reserve(int level, int slot, int lo, int hi) { lane(level, slot).push_back({lo, hi}); }
    bool branchFree(int x) const
    {
        for (int b : branches)
            if (std::abs(b - x) < 3) return false;
        if (!steel) return true;
        int into_bay = ((x - x0) % kBay + kBay) % kBay;  // keep clear of the portal frames
        return into_bay >= 3 && into_bay <= kBay - 3;
    }
};

// Where a pipe leaves its equipment.
struct Nozzle {
    Grid point;             // first point of the pipe
    Grid dir;               // unit axis direction the pipe leaves in
    int pipe_class = 1;
    bool flanged = true;    // a visible flange; false where the start is buried in a shell
    int out = 0;            // for sideways nozzles: how far out before turning
    int min_run = 0;        // lowest height at which the pipe may cross to the rack
    int max_run = 1 << 20;  // highest (the floor above)
};

// A pipe routed on the grid.
struct PipeRun {
    std::vector<Grid> points;
    int pipe_class = 1;
    bool flange_start = true, flange_end = true;
    bool valve = false;  // on the first straight long enough for one
    ValveStyle valve_style = ValveStyle::Gate;
    int max_spool = 24;
    glm::vec3 colour{0.6f};
};

// Colour and valve choices for a routed run.
PipeRun finishRun(std::vector<Grid> points, int pipe_class, bool flange_start, bool flange_end, Rng& rng);

// Routes every nozzle: a share are paired across the rack, the rest leave at a rack end.
void routeNozzles(Unit& u, Rack& rack, std::vector<Nozzle> near, std::vector<Nozzle> far, std::vector<PipeRun>& runs);

// Straight pipes the full length of every lane still empty: the rack's through traffic.
void addThroughLines(Rack& rack, Rng& rng, std::vector<PipeRun>& runs);

// Places a routed run: straights split into spools, elbows at the corners, perhaps a valve.
void emitPipe(Unit& u, const PipeRun& run);

// Portal frames (or sleepers at grade) every bay, carrying the lanes.
void buildRack(Unit& u, const Rack& rack);

// Shoes under every carried pipe on every portal or sleeper it passes.
void addShoes(Unit& u, const Rack& rack);

}  // namespace tessera::plant
