#pragma once
// The clip builders the procedural characters (crowd/procedural_characters.h) are animated
// with: periodic curves sampled into glTF channels, gaits, travelling waves.
//
// Every builder makes channels that span the whole clip, keys from 0 to the clip's duration,
// whose last key repeats the first key's value bit for bit, so that the clip loops without a
// seam. A curve is a function of the loop's phase in [0, 1). Rotations are about the joints'
// local axes, which the procedural bind poses align with the mesh's (crowd/procedural_body.h):
// X across the body, Y up, Z forwards.

#include <cstdint>
#include <functional>
#include <span>
#include <string>

#include <glm/glm.hpp>
#include <glm/gtc/quaternion.hpp>

#include "crowd/character.h"

namespace tessera {

inline constexpr uint32_t kClipKeys = 16;  // keys per loop of the sampled curves: smooth under linear interpolation

// The joints' local axes in a procedural bind pose.
inline constexpr glm::vec3 kAcross{1.0f, 0.0f, 0.0f};  // towards the character's left
inline constexpr glm::vec3 kUp{0.0f, 1.0f, 0.0f};
inline constexpr glm::vec3 kForward{0.0f, 0.0f, 1.0f};

// Where `joint` is in the bind pose, mesh space.
glm::vec3 bindPosition(const Character& character, uint32_t joint);

// A clip named `name` of `duration` seconds, with no channels yet.
Animation loopingClip(std::string name, float duration);

// The rotation by `angle` radians about the unit `axis`.
glm::quat turn(glm::vec3 axis, float angle);

// Linear channels sampling `curve` at phases 0, 1/keys, ..., 1 of the clip (`keys` + 1 keys).
void addRotationCurve(Animation& clip, uint32_t joint, const std::function<glm::quat(float)>& curve,
                      uint32_t keys = kClipKeys);
void addTranslationCurve(Animation& clip, uint32_t joint, const std::function<glm::vec3(float)>& curve,
                         uint32_t keys = kClipKeys);

// A rotation about `axis` swinging `cycles` times per clip around `offset`.
struct Sway {
    glm::vec3 axis = kAcross;
    float amplitude = 0.1f;  // radians
    float delay = 0.0f;      // when the swing first passes `offset` rising, in its own cycles
    float offset = 0.0f;     // radians
    uint32_t cycles = 1;

    // offset + amplitude * sin(2 pi (cycles * phase - delay))
    float angle(float phase) const;
};

// Adds the sway's rotation of `joint` (Linear).
void addSway(Animation& clip, uint32_t joint, const Sway& sway);

// The sway of the matching joint on the other side of the body (mirrored across x = 0): turns
// about X stay, turns about Y and Z reverse.
Sway mirrored(Sway sway);

// A breath: a rotation about `axis` easing from none to `angle` at half the clip and back
// (CubicSpline keys with flat tangents).
void addBreath(Animation& clip, uint32_t joint, glm::vec3 axis, float angle);

// Held rotations about `axis` (Step): angles[i] radians from phases[i] of the clip on. phases
// start at 0 and increase below 1; the last angle equals the first, so that the loop adds no
// jump; a last key at the clip's end repeats it. Same lengths.
void addHeldTurns(Animation& clip, uint32_t joint, glm::vec3 axis, std::span<const float> phases,
                  std::span<const float> angles);

// Held uniform scales (Step), as addHeldTurns.
void addHeldScales(Animation& clip, uint32_t joint, std::span<const float> phases, std::span<const float> scales);

// Where a foot is in its cycle: reach in [-1, 1] (+1: as far forwards as it goes), lift in
// [0, 1] (0: planted).
struct FootPhase {
    float reach = 0.0f;
    float lift = 0.0f;
};

// A foot planted for the first `stance` (0..1) of the cycle, moving from reach +1 to -1 at
// constant speed, then swung forwards, lifted as a half sine.
FootPhase footPhase(float phase, float stance);

// The ground speed of a gait whose planted feet travel `step` mesh units backwards during the
// `stance` fraction of a `duration`-second cycle: what makes its feet not skate.
inline float gaitSpeed(float step, float stance, float duration) { return step / (stance * duration); }

// A leg below its hip swinging about X (the hip above the ankle in the bind pose).
struct LegGait {
    uint32_t hip = 0, knee = 0, ankle = 0;
    float length = 1.0f;     // hip to ankle, mesh units
    float reach = 0.2f;      // how far the ankle goes forwards and backwards of below the hip (< length)
    float knee_bend = 0.8f;  // radians at the height of the swing; positive folds the shin backwards
    float phase = 0.0f;      // this leg's offset in the cycle
};

// Adds the leg's hip, knee and ankle rotations: the hip swings the ankle's horizontal
// position linearly over the stance, the knee bends with the lift, the ankle keeps the foot level.
void addLegGait(Animation& clip, const LegGait& leg, float stance);

// How far the hips must drop at `phase` for the straightest planted leg to keep its foot on the
// ground (a swinging leg is shorter than its length below the hip).
float hipDrop(std::span<const LegGait> legs, float stance, float phase);

// A sprawled leg (a spider's), planted for `stance` of the cycle like a LegGait's foot.
struct SweepGait {
    uint32_t base = 0;  // the joint at the body
    uint32_t fold = 0;  // the next joint out
    glm::vec2 direction{1.0f, 0.0f};  // from the base to the tip in the XZ plane (unit, left side)
    float radius = 0.3f;     // horizontal distance from the base to the tip
    float step = 0.1f;       // how far the planted tip travels along Z
    float lift = 0.3f;       // radians the base raises the leg by at the height of the swing
    float fold_angle = 0.3f; // radians the next joint turns by then (negative: towards the body)
    float phase = 0.0f;      // this leg's offset in the cycle
    bool right = false;      // the leg is on the right (-X): direction and turns mirrored
};

// Adds the base's rotation, sweeping about Y so that the planted tip moves straight back along Z
// at constant speed and lifting the leg while it swings, and the fold joint's.
void addSweepGait(Animation& clip, const SweepGait& leg, float stance);

// A wave travelling down a chain of joints (a tail, a snake's body), from its first joint on.
struct TravellingWave {
    glm::vec3 axis = kUp;
    float amplitude = 0.3f;  // radians
    float lag = 0.1f;        // cycles each link trails the one before it
    uint32_t cycles = 1;     // waves per clip

    // How far link `link` (the bone from chain joint `link` on) turns about `axis` from its rest
    // direction: amplitude * sin(2 pi (cycles * phase - link * lag)).
    float heading(size_t link, float phase) const;
};

// Adds each chain joint's rotation: the turn from its parent link's heading to its own.
void addTravellingWave(Animation& clip, std::span<const uint32_t> chain, const TravellingWave& wave);

// The translation of `root` (the chain's first joint's parent) that keeps the chain's joints'
// centroid where it is in the bind pose while `wave` bends the chain, so that the body undulates
// about its place instead of swinging around its first joint.
void addWaveCentring(Animation& clip, const Character& character, uint32_t root, std::span<const uint32_t> chain,
                     const TravellingWave& wave);

}  // namespace tessera
