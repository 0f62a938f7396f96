#pragma once
// Internal to the plant generator: the unit being built (its budget, random stream and paint)
// and the helpers that place single parts in it: transforms, colours by part kind, steel
// sections, and equipment on the piping grid.

#include <array>

#include <glm/glm.hpp>

#include "plant/part_cache.h"
#include "plant/part_meshes.h"
#include "plant/plant_common.h"

namespace tessera::plant {

// ---------------------------------------------------------------------------------------------
// Transforms: rigid, and axis-aligned wherever possible so they are exact.

// Local Z along z_axis and local Y along y_axis (perpendicular unit vectors).
glm::mat4 orient(glm::vec3 origin, glm::vec3 z_axis, glm::vec3 y_axis);

// Rotation by quarter turns about Y: one turn takes local +Z to +X and local +X to -Z.
glm::mat4 turned(glm::vec3 origin, int quarter_turns);

glm::mat4 at(glm::vec3 origin);

// Local Z running from a towards b.
glm::mat4 alongSegment(glm::vec3 a, glm::vec3 b);

// ---------------------------------------------------------------------------------------------
// Colours by part kind; per-object variation comes from the Placer.

inline constexpr glm::vec3 kConcrete{0.62f, 0.61f, 0.58f};
inline constexpr glm::vec3 kAsphalt{0.24f, 0.24f, 0.25f};
inline constexpr glm::vec3 kGratingGrey{0.45f, 0.46f, 0.45f};
inline constexpr glm::vec3 kSafetyYellow{0.95f, 0.74f, 0.1f};
inline constexpr glm::vec3 kVesselWhite{0.84f, 0.85f, 0.83f};
inline constexpr glm::vec3 kTankWhite{0.93f, 0.93f, 0.9f};
inline constexpr glm::vec3 kPumpBlue{0.15f, 0.32f, 0.62f};
inline constexpr std::array<glm::vec3, 2> kValveColours{{{0.72f, 0.12f, 0.1f}, {0.2f, 0.35f, 0.7f}}};
inline constexpr std::array<glm::vec3, 4> kSteelColours{{{0.78f, 0.56f, 0.16f}, {0.52f, 0.23f, 0.16f}, {0.36f, 0.41f, 0.47f}, {0.3f, 0.45f, 0.32f}}};
inline constexpr std::array<glm::vec3, 7> kServiceColours{{{0.56f, 0.57f, 0.56f}, {0.82f, 0.82f, 0.8f}, {0.22f, 0.5f, 0.28f},
                                                           {0.86f, 0.72f, 0.2f}, {0.46f, 0.31f, 0.18f}, {0.72f, 0.14f, 0.1f},
                                                           {0.4f, 0.58f, 0.78f}}};

// ---------------------------------------------------------------------------------------------
// Unit context: the budget, the unit's random stream and its paint, plus placement helpers.

struct Unit {
    Placer& placer;
    Rng& rng;
    glm::vec3 steel;
    int width = 0, depth = 0;  // footprint, grid steps

    void add(const PartKey& key, const glm::mat4& transform, glm::vec3 colour) { placer.add(key, transform, colour); }
};

// A box standing on `base` (the centre of its bottom face).
void addBox(Unit& u, glm::vec3 base, glm::vec3 size, glm::vec3 colour);

// A column standing on `base`, web along X.
void addColumn(Unit& u, glm::vec3 base, float height, Beam profile, glm::vec3 colour);

// A horizontal beam whose top flange is at `top`, running from `start` along `dir`.
void addBeam(Unit& u, glm::vec3 start, glm::vec3 dir, float length, float top, Beam profile, glm::vec3 colour);

void addBrace(Unit& u, glm::vec3 a, glm::vec3 b, glm::vec3 colour);

// A railing section from `start` running along +X, or along +Z.
void addRailing(Unit& u, glm::vec3 start, int length, bool along_z);

// The unit's concrete pad, and asphalt out to the middle of the surrounding roads.
void addPad(Unit& u);

// ---------------------------------------------------------------------------------------------
// Equipment.

// The grid z of a point just inside a vertical shell (centre z, radius) at x offset `offset`.
int insideShell(int centre_z, float radius, float offset, int side);

// A vertical vessel on the grid; returns its top (grid).
int addVessel(Unit& u, Grid base, int radius, int height, Roof roof, glm::vec3 colour);

// Ring platforms every 6 m and caged ladders between them on the +Z side of a vessel.
void addPlatformsAndLadders(Unit& u, Grid centre, int radius, int height);

// A pump whose suction faces +Z, at grid point (x, 0, z) of its base centre.
void addPump(Unit& u, Grid base, int pipe_class);

// A horizontal drum (or exchanger) along X standing at base; returns its top (grid).
int addDrum(Unit& u, Grid base, int radius, int length, bool exchanger);

}  // namespace tessera::plant
