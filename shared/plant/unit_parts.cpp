// Placing single parts in a unit: the transforms, steel and concrete sections, and equipment.
// Each helper turns engineering dimensions into a part key and a rigid transform.

#include "plant/deterministic_fp.h"  // first: see there

#include "plant/unit_parts.h"

#include <cmath>
#include <vector>

namespace tessera::plant {

glm::mat4 orient(glm::vec3 origin, glm::vec3 z_axis, glm::vec3 y_axis)
{
    glm::vec3 x_axis = glm::cross(y_axis, z_axis);
    return glm::mat4(glm::vec4(x_axis, 0), glm::vec4(y_axis, 0), glm::vec4(z_axis, 0), glm::vec4(origin, 1));
}

glm::mat4 turned(glm::vec3 origin, int quarter_turns)
{
    static constexpr std::array<glm::vec3, 4> kZ{{{0, 0, 1}, {1, 0, 0}, {0, 0, -1}, {-1, 0, 0}}};
    return orient(origin, kZ[quarter_turns & 3], {0, 1, 0});
}

glm::mat4 at(glm::vec3 origin) { return turned(origin, 0); }

glm::mat4 alongSegment(glm::vec3 a, glm::vec3 b)
{
    glm::vec3 z = glm::normalize(b - a);
    glm::vec3 helper = std::abs(z.y) < 0.9f ? glm::vec3(0, 1, 0) : glm::vec3(1, 0, 0);
    glm::vec3 x = glm::normalize(glm::cross(helper, z));
    return orient(a, z, glm::cross(z, x));
}

void addBox(Unit& u, glm::vec3 base, glm::vec3 size, glm::vec3 colour)
{
    u.add({Part::Box, centimetres(size.x), centimetres(size.y), centimetres(size.z)}, at(base), colour);
}

void addColumn(Unit& u, glm::vec3 base, float height, Beam profile, glm::vec3 colour)
{
    u.add({Part::Beam, profile, centimetres(height)}, orient(base, {0, 1, 0}, {1, 0, 0}), colour);
}

void addBeam(Unit& u, glm::vec3 start, glm::vec3 dir, float length, float top, Beam profile, glm::vec3 colour)
{
    glm::vec3 origin(start.x, top - kBeams[profile].depth * 0.5f, start.z);
    u.add({Part::Beam, profile, centimetres(length)}, orient(origin, dir, {0, 1, 0}), colour);
}

void addBrace(Unit& u, glm::vec3 a, glm::vec3 b, glm::vec3 colour)
{
    u.add({Part::Tube, 80, centimetres(glm::length(b - a))}, alongSegment(a, b), colour);
}

void addRailing(Unit& u, glm::vec3 start, int length, bool along_z)
{
    u.add({Part::Railing, length}, turned(start, along_z ? 3 : 0), kSafetyYellow);
}

void addPad(Unit& u)
{
    float w = metres(u.width), d = metres(u.depth);
    addBox(u, {w * 0.5f, -0.2f, d * 0.5f}, {w, 0.2f, d}, kConcrete);
    addBox(u, {w * 0.5f, -0.25f, d * 0.5f}, {w + kRoad, 0.2f, d + kRoad}, kAsphalt);
}

int insideShell(int centre_z, float radius, float offset, int side)
{
    float half_chord = std::sqrt(radius * radius - offset * offset);
    return centre_z + side * static_cast<int>(std::floor(half_chord / kStep - 0.4f));
}

int addVessel(Unit& u, Grid base, int radius, int height, Roof roof, glm::vec3 colour)
{
    u.add({Part::Vessel, radius, height, static_cast<int>(roof)}, at(metres(base)), colour);
    return base.y + height + (roof == Roof::Dome ? radius / 2 : 0);
}

void addPlatformsAndLadders(Unit& u, Grid centre, int radius, int height)
{
    std::vector<int> landings;
    for (int y = kBay; y < height - 4; y += kBay) landings.push_back(y);
    landings.push_back(height);
    int below = 0;
    glm::vec3 ladder(metres(centre.x), 0.0f, metres(centre.z + radius) + 1.15f);
    for (int y : landings) {
        u.add({Part::Platform, radius, 4}, at({metres(centre.x), metres(y), metres(centre.z)}), kGratingGrey);
        ladder.y = metres(below);
        u.add({Part::Ladder, y - below}, at(ladder), kSafetyYellow);
        below = y;
    }
}

void addPump(Unit& u, Grid base, int pipe_class)
{
    u.add({Part::Pump, pipe_class}, at(metres(base)), kPumpBlue);
}

int addDrum(Unit& u, Grid base, int radius, int length, bool exchanger)
{
    u.add({Part::Drum, radius, length, exchanger ? 1 : 0}, turned(metres(base), 1), exchanger ? kSteelColours[2] * 1.2f : kVesselWhite);
    return base.y + 2 * radius + steps(kSaddleHeight);
}

}  // namespace tessera::plant
