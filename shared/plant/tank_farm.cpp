// A tank farm: one or two rows of cone-roof tanks, or a row of spheres, inside a bund wall,
// with a sleeper way along the south side that takes their pipes.

#include "plant/deterministic_fp.h"  // first: see there

#include "plant/tank_farm.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "plant/pipe_routing.h"

namespace tessera::plant {
namespace {

// A concrete wall from a to b (axis-aligned, on the ground) in lengths of about 10 m.
void addWall(Unit& u, glm::vec2 a, glm::vec2 b)
{
    float length = glm::length(b - a);
    int pieces = std::max(1, static_cast<int>(std::ceil(length / 10.0f)));
    float piece = length / static_cast<float>(pieces);
    glm::vec2 dir = (b - a) / length;
    glm::vec3 size = dir.x != 0.0f ? glm::vec3(piece, 1.2f, 0.3f) : glm::vec3(0.3f, 1.2f, piece);
    for (int p = 0; p < pieces; ++p) {
        glm::vec2 mid = a + dir * (piece * (static_cast<float>(p) + 0.5f));
        addBox(u, {mid.x, 0.0f, mid.y}, size, kConcrete);
    }
}

// A cone-roof storage tank on its plinth with roof railing and ladder. Front-row tanks pipe
// straight out towards the sleepers; back-row ones sideways into the gap beside them first.
void addStorageTank(Unit& u, Grid c, int radius, bool front_row, int gap_side, std::vector<Nozzle>& nozzles)
{
    glm::vec3 centre = metres(c);
    int height = 8 * u.rng.range(4, 9);
    u.add({Part::Vessel, radius + 2, 1, static_cast<int>(Roof::Flat)}, at(centre), kConcrete);
    addVessel(u, c, radius, height, Roof::Cone, kTankWhite);
    u.add({Part::Platform, radius, 3}, at(centre + glm::vec3(0, metres(height), 0)), kGratingGrey);
    u.add({Part::Ladder, height}, at(centre + glm::vec3(0, 0, metres(radius) + 0.9f)), kSafetyYellow);
    int pipe_class = u.rng.range(1, 3);
    if (!front_row) {
        Nozzle n{{c.x + gap_side * (radius - 1), 7, c.z}, {gap_side, 0, 0}, pipe_class, false};
        n.out = 20;  // half the 10 m gap
        nozzles.push_back(n);
        return;
    }
    for (int side : {-1, 1}) {
        int offset = side * (radius / 2);
        Nozzle n{{c.x + offset, 7, insideShell(c.z, metres(radius), metres(offset), -1)}, {0, 0, -1}, pipe_class, false};
        n.out = 4 + kPipeClasses[pipe_class].bend;
        nozzles.push_back(n);
    }
}

}  // namespace

void buildTankFarm(Unit& u)
{
    Rng& rng = u.rng;
    bool spheres = rng.chance(0.3);
    int nx = rng.range(2, 4), nz = spheres ? 1 : rng.range(1, 2);
    int radius = spheres ? 4 * rng.range(5, 8) : 4 * rng.range(6, 13);
    int pitch = 2 * radius + 40;  // 10 m between shells

    Rack rack;
    rack.steel = false;
    rack.z_centre = 20;
    rack.levels = {3};  // 0.75 m: pipes on sleepers
    rack.x1 = nx * pitch;
    rack.init();
    int first_row = rack.z_centre + rack.half_width + 16 + radius;
    u.width = rack.x1;
    u.depth = first_row + (nz - 1) * pitch + radius + 16;
    addPad(u);
    buildRack(u, rack);

    std::vector<Nozzle> nozzles;
    for (int j = 0; j < nz; ++j) {
        for (int i = 0; i < nx; ++i) {
            Grid c(pitch / 2 + i * pitch, 0, first_row + j * pitch);
            if (spheres) {  // outlet from the bottom, under the bracing and between the legs
                u.add({Part::Sphere, radius}, at(metres(c)), kTankWhite);
                nozzles.push_back({{c.x, steps(kSphereLegHeight) + 1, c.z}, {0, -1, 0}, rng.range(1, 2), false});
                continue;
            }
            int gap_side = i == 0 ? 1 : (i + 1 == nx ? -1 : (rng.chance(0.5) ? 1 : -1));
            addStorageTank(u, c, radius, j == 0, gap_side, nozzles);
        }
    }
    float x0 = 1.0f, x1 = metres(u.width) - 1.0f, z0 = metres(first_row - radius) - 2.0f, z1 = metres(u.depth) - 1.0f;
    addWall(u, {x0, z0}, {x1, z0});
    addWall(u, {x0, z1}, {x1, z1});
    addWall(u, {x0, z0}, {x0, z1});
    addWall(u, {x1, z0}, {x1, z1});

    std::vector<PipeRun> runs;
    routeNozzles(u, rack, nozzles, {}, runs);
    addThroughLines(rack, rng, runs);
    for (const PipeRun& run : runs) emitPipe(u, run);
    addShoes(u, rack);
}

}  // namespace tessera::plant
