#pragma once
// The built-in characters a crowd uses when no character file is given: five skinned,
// animated creatures of distinct silhouettes, each built from tubes and ellipsoids along its
// skeleton (crowd/procedural_body.h) and animated by looping clips (crowd/procedural_motion.h).
//
//   biped      a person, 1.8 m tall: head, torso, arms with hands and thumbs, legs with feet
//   quadruped  a dog-like animal, 1 m at the shoulder: head with snout, jaw and ears, tail
//   spider     eight legs of three segments each, pedipalps and fangs, about 1 m across
//   winged     a bird-like creature: two legs, two large wings (3 m span), neck, beak, tail
//   serpent    a snake 3.4 m long: a segmented body, head with jaw and tongue
//
// Every character is valid (crowd/character.h: validateCharacter), has 4,000 to 8,000
// triangles and 30 to 70 joints, stands with its lowest point at y = 0 in the bind pose, faces
// +Z with Y up, in metres, and has the looping clips "walk" and "idle" (the pose at the clip's
// duration equals the pose at 0). Its walk_speed is the ground speed its walk's stride implies,
// so that a crowd moving it at that speed keeps its feet planted. Each body part is its own
// chart; where two parts of one surface meet (elbow, knee, wrist, leg and tail joints) the
// ring of vertices there is split into one copy per chart with equal positions, normals and
// skin weights. The output depends on nothing but the name: equal bytes on every call.

#include <span>
#include <string_view>

#include "crowd/character.h"

namespace tessera {

// The built-in characters' names in their fixed order: "biped", "quadruped", "spider",
// "winged", "serpent".
std::span<const std::string_view> proceduralCharacterNames();

// Builds the built-in character `name` (one of proceduralCharacterNames(); its Character::name
// is `name`). Throws InputError naming `name` and listing the known names when it is none of them.
Character makeProceduralCharacter(std::string_view name);

}  // namespace tessera
