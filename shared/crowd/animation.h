#pragma once
// Evaluating a character's animations and skinning its vertices on the CPU (crowd/character.h).
//
// This is the reference the device's skinning is checked against, and what the animated
// bounds and the device's pose blocks are computed with. glTF 2.0's rules: linear
// interpolation of translation and scale, spherical interpolation of rotations on the shorter
// arc, step holds the earlier key, cubic-spline is the Hermite spline of the in- and
// out-tangents scaled by the key interval (rotations normalised after). Before the first key a channel holds the first
// value, after the last the last one. Clips loop: time t plays at t mod duration.

#include <cstdint>
#include <span>
#include <vector>

#include <glm/glm.hpp>

#include "crowd/character.h"

namespace tessera {

// The value of `channel` at `time` seconds (times outside its keys clamp to them): xyz for
// translation and scale, a unit quaternion (x, y, z, w) for rotation.
glm::vec4 sampleChannel(const AnimationChannel& channel, float time);

// Every joint's local pose at `time` (looped over the clip's duration) of animation
// `animation` (< character.animations.size()): the rest pose with the clip's channels applied.
void evaluatePose(const Character& character, uint32_t animation, float time, std::vector<JointPose>& out);

// The skinning matrix of every joint for a pose: global(j) * inverse_bind[j], mesh space to
// skinned mesh space. out.size() == joints.
void skinningMatrices(const Character& character, std::span<const JointPose> pose, std::vector<glm::mat4>& out);

// A vertex skinned by `matrices`: the weighted sum of the matrices applied to its position;
// the normal by the same sum's linear part, normalised (exact for rigid joints).
Vertex skinVertex(const Vertex& vertex, const SkinWeights& skin, std::span<const glm::mat4> matrices);

// The time, in seconds, of sample `index` of a clip sampled `rate` times a second.
inline float sampleTime(uint32_t index, float rate) { return float(index) / rate; }

}  // namespace tessera
