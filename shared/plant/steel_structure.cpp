// The steel structure of a process unit, built bay by bay and floor by floor.

#include "plant/deterministic_fp.h"  // first: see there

#include "plant/steel_structure.h"

#include <array>

namespace tessera::plant {
namespace {

constexpr float kFloorHeight = 5.0f;  // between structure floors

float floorY(int floor) { return kFloorHeight * static_cast<float>(floor); }

}  // namespace

void buildFrame(Unit& u, const Structure& s)
{
    float ox = metres(s.x0), oz = metres(s.z0);
    float top = floorY(s.floors) - 0.03f;
    for (int i = 0; i <= s.nx; ++i) {
        for (int j = 0; j <= s.nz; ++j) {
            glm::vec3 node(ox + kBayMetres * static_cast<float>(i), 0.0f, oz + kBayMetres * static_cast<float>(j));
            addBox(u, node, {0.8f, 0.3f, 0.8f}, kConcrete);
            for (int f = 0; f < s.floors; ++f) {  // one column piece per storey, as fabricated
                float y0 = f == 0 ? 0.3f : floorY(f), y1 = f + 1 == s.floors ? top : floorY(f + 1);
                addColumn(u, {node.x, y0, node.z}, y1 - y0, kColumnSection, u.steel);
            }
        }
    }
    // X bracing in the end frames.
    for (int f = 0; f < s.floors; ++f) {
        float y0 = f == 0 ? 0.3f : floorY(f), y1 = floorY(f + 1) - 0.5f;
        for (int i : {0, s.nx}) {
            float x = ox + kBayMetres * static_cast<float>(i);
            addBrace(u, {x, y0, oz}, {x, y1, oz + kBayMetres}, u.steel);
            addBrace(u, {x, y0, oz + kBayMetres}, {x, y1, oz}, u.steel);
        }
    }
}

void buildFloor(Unit& u, const Structure& s, int floor)
{
    float ox = metres(s.x0), oz = metres(s.z0), y = floorY(floor), beam_top = y - 0.03f;
    auto bx = [&](int i) { return ox + kBayMetres * static_cast<float>(i); };
    auto bz = [&](int j) { return oz + kBayMetres * static_cast<float>(j); };
    for (int j = 0; j <= s.nz; ++j)
        for (int i = 0; i < s.nx; ++i) addBeam(u, {bx(i), 0, bz(j)}, {1, 0, 0}, kBayMetres, beam_top, kMainBeam, u.steel);
    for (int i = 0; i <= s.nx; ++i)
        for (int j = 0; j < s.nz; ++j) addBeam(u, {bx(i), 0, bz(j)}, {0, 0, 1}, kBayMetres, beam_top, kMainBeam, u.steel);
    for (int j = 0; j < s.nz; ++j)
        for (int i = 0; i < s.nx; ++i) addBeam(u, {bx(i), 0, bz(j) + 3.0f}, {1, 0, 0}, kBayMetres, beam_top, kSecondaryBeam, u.steel);
    // Grating: 1 m x 3 m panels, twelve per bay, bars across the 1 m span.
    for (int j = 0; j < s.nz; ++j)
        for (int i = 0; i < s.nx; ++i)
            for (int p = 0; p < 12; ++p) {
                glm::vec3 corner(bx(i) + 3.0f * static_cast<float>(p / 6), y, bz(j) + static_cast<float>(p % 6 + 1));
                u.add({Part::Grating, 4, kBay / 2}, turned(corner, 1), kGratingGrey);
            }
    // Railings round the edge in 3 m sections, open where the stair arrives.
    for (int i = 0; i < 2 * s.nx; ++i) {
        float x = ox + 3.0f * static_cast<float>(i);
        if (i > 1) addRailing(u, {x, y, bz(0) + 0.05f}, kBay / 2, false);
        addRailing(u, {x, y, bz(s.nz) - 0.05f}, kBay / 2, false);
    }
    for (int j = 0; j < 2 * s.nz; ++j) {
        float z = oz + 3.0f * static_cast<float>(j);
        addRailing(u, {bx(0) + 0.05f, y, z}, kBay / 2, true);
        addRailing(u, {bx(s.nx) - 0.05f, y, z}, kBay / 2, true);
    }
}

void buildStairTower(Unit& u, const Structure& s)
{
    float ox = metres(s.x0), oz = metres(s.z0);
    PartKey flight{Part::Stair, 10, 14, 4};  // 2.5 m rise over 3.5 m, 1 m wide
    for (int f = 0; f < s.floors; ++f) {
        float y = floorY(f);
        u.add(flight, turned({ox + 0.6f, y, oz - 1.75f}, 1), kSafetyYellow);
        u.add({Part::Grating, 5, 9}, at({ox + 4.1f, y + 2.5f, oz - 2.25f}), kGratingGrey);
        u.add(flight, turned({ox + 4.1f, y + 2.5f, oz - 0.7f}, 3), kSafetyYellow);
        u.add({Part::Grating, 5, 9}, at({ox - 0.65f, y + kFloorHeight, oz - 2.25f}), kGratingGrey);
    }
    float height = floorY(s.floors);
    for (glm::vec2 p : {glm::vec2(ox - 0.65f, oz - 2.25f), glm::vec2(ox + 5.35f, oz - 2.25f), glm::vec2(ox + 5.35f, oz - 0.25f)})
        addColumn(u, {p.x, 0.0f, p.y}, height, kLightSection, u.steel);
}


void addStructureEquipment(Unit& u, const Structure& s, std::vector<Nozzle>& nozzles)
{
    for (int f = 1; f <= s.floors; ++f) {
        for (int j = 0; j < s.nz; ++j) {
            for (int i = 0; i < s.nx; ++i) {
                if (!u.rng.chance(0.4)) continue;
                int radius = u.rng.range(3, 5), length = u.rng.pick(std::array<int, 3>{12, 14, 16});
                Grid base(s.x0 + kBay * i + 12, steps(floorY(f)), s.z0 + kBay * j + 12);
                int top = addDrum(u, base, radius, length, false);
                if (j + 1 < s.nz) continue;
                for (int side : {-1, 1}) {
                    Nozzle n;
                    n.point = {base.x + side * (length / 4), top, base.z};
                    n.dir = {0, 1, 0};
                    n.pipe_class = u.rng.range(0, 2);
                    if (f < s.floors) n.max_run = steps(floorY(f + 1) - 1.0f);
                    nozzles.push_back(n);
                }
            }
        }
    }
}

}  // namespace tessera::plant
