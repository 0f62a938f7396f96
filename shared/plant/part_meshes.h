#pragma once
// Parametric meshes of the parts the procedural plant is built from.
//
// Every builder returns one part in its own local frame (stated per function): metres, Y up,
// unit normals that are smooth across curved surfaces and split at hard edges, triangles
// counter-clockwise seen from outside. The tessellation depends only on the arguments, and
// all trigonometry is done without libm, so equal arguments give bit-identical meshes on every
// machine: the generator's instancing and determinism rely on both.

#include <cstdint>
#include <vector>

#include <glm/glm.hpp>

#include "scene/scene.h"

namespace tessera {

struct PartMesh {
    std::vector<Vertex> vertices;
    std::vector<uint32_t> indices;  // mesh-local, 3 per triangle

    uint32_t triangleCount() const { return static_cast<uint32_t>(indices.size() / 3); }
};

// Flange size on a pipe of `pipe_radius`; valves and spools share it so joints line up.
float flangeRadius(float pipe_radius);
float flangeThickness(float pipe_radius);

// Pipe spool along +Z from z=0 to z=length, with a flange at either end where asked (a plain
// end is closed by a disc; it sits inside an elbow or a vessel wall).
PartMesh makePipeSpool(float radius, float length, bool flange_start, bool flange_end);

// Elbow (a torus section): enters at the origin heading +Z and bends towards +X about the centre
// (bend_radius, 0, 0); a 90 degree elbow leaves at (bend_radius, 0, bend_radius) heading +X.
PartMesh makeElbow(float radius, float bend_radius, float angle_degrees);

enum class ValveStyle : uint8_t { Gate, Control };

// Flanged valve: flow along +Z from z=0 to z=length; stem and hand wheel (gate) or diaphragm
// actuator (control) up +Y.
PartMesh makeValve(float pipe_radius, float length, ValveStyle style);

// End-suction pump on a base plate standing on y=0, motor towards -Z. The suction flange face is
// at kPumpSuction facing +Z; the discharge flange face is at kPumpDischarge facing +Y.
inline constexpr glm::vec3 kPumpSuction{0.0f, 0.75f, 0.75f};
inline constexpr glm::vec3 kPumpDischarge{0.0f, 1.5f, 0.0f};
PartMesh makePump(float pipe_radius);

enum class Roof : uint8_t { Flat, Cone, Dome };

// Vertical vessel or tank around the Y axis standing on y=0: a flat bottom, a shell `height`
// high, then the roof: kDome is a 2:1 elliptical head (radius/2 high), kCone rises radius/5.
PartMesh makeVerticalVessel(float radius, float height, Roof roof);

// Horizontal drum on two saddles standing on y=0. The axis runs along Z at
// y = radius + kSaddleHeight; the shell spans z in [-length/2, length/2] and 2:1 heads close it.
// With `channel`, a heat exchanger's flanged channel at +Z.
inline constexpr float kSaddleHeight = 0.5f;
PartMesh makeHorizontalVessel(float radius, float length, bool channel);

// Spherical tank centred at (0, radius + kSphereLegHeight, 0) on braced legs standing on y=0.
inline constexpr float kSphereLegHeight = 2.0f;
PartMesh makeSphereTank(float radius);

// Rolled I-section along +Z from z=0 to z=length, centred on the Z axis, web along Y.
PartMesh makeIBeam(float depth, float width, float length);

// Round tube along +Z from z=0 to z=length (bracing).
PartMesh makeTube(float radius, float length);

// Axis-aligned box from `min` to `max` (pedestals, shoes, walls, slabs).
PartMesh makeBox(glm::vec3 min, glm::vec3 max);

// Floor grating panel: top face at y=0, x in [0, width], z in [0, length]; bearing bars run
// along X, so `width` is the short span.
PartMesh makeGrating(float width, float length);

// Guard railing along +X from x=0 to x=length standing on y=0: posts, hand and knee rails,
// toe board.
PartMesh makeRailing(float length);

// Stair flight climbing from (0, 0, 0) to (0, rise, going) along +Z, `width` across X,
// with stringers and hand rails on both sides.
PartMesh makeStairFlight(float rise, float going, float width);

// Caged ladder from y=0 up to y=height; rungs along X in the plane z=0, cage towards +Z.
PartMesh makeLadder(float height);

// Circular platform around a vessel: an annular floor from inner_radius to inner_radius + width
// with its top at y=0, toe plate and railing on the outer edge.
PartMesh makeRingPlatform(float inner_radius, float width);

}  // namespace tessera
