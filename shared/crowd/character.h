#pragma once
// A skinned, animated character (dissertation ch. 5): one triangle mesh bound to a skeleton by
// per-vertex joint weights, and the skeleton's animations. Built by the procedural set
// (crowd/procedural_characters.h) or loaded from glTF 2.0 (loaders/gltf_character.h); both
// produce exactly this, checked by validateCharacter().
//
// Skinning follows glTF 2.0: a vertex p (mesh space) goes to
//   sum_k weights[k] * (global(joints[k]) * inverse_bind[joints[k]]) * p
// where global(j) = global(parent(j)) * local(j), local(j) = T * R * S of the joint's pose, and
// a root's global is its `root_parent` matrix times its local (the transforms of the non-joint
// nodes above the skeleton). The mesh node's own transform is ignored, as glTF says.
//
// Vertices are distinct (position, normal, attributes) tuples: a vertex on a texture seam is
// one vertex per side (the dissertation's UV-guided rebuild), and `chart` names the side: the
// connected patch of triangles (a UV island) it belongs to. Every triangle's three corners are
// of one chart; LOD preprocessing never makes a triangle span two.

#include <cstdint>
#include <string>
#include <vector>

#include <glm/glm.hpp>
#include <glm/gtc/quaternion.hpp>

#include "scene/scene.h"

namespace tessera {

inline constexpr uint32_t kMaxJointInfluences = 4;
inline constexpr uint32_t kMaxJoints = 256;  // joints per character (16-bit joint indices, one pose block)

// A vertex's joints and weights: weights >= 0 summing to one (within 1e-4), unused slots
// weight 0 and joint 0. 24 bytes: a page of the device's pool holds 64, as of vertices.
struct SkinWeights {
    uint16_t joints[kMaxJointInfluences] = {0, 0, 0, 0};
    float weights[kMaxJointInfluences] = {1.0f, 0.0f, 0.0f, 0.0f};
};
static_assert(sizeof(SkinWeights) == 24);

// A joint's local transform, T * R * S.
struct JointPose {
    glm::vec3 translation{0.0f};
    glm::quat rotation{1.0f, 0.0f, 0.0f, 0.0f};  // w, x, y, z; unit length
    glm::vec3 scale{1.0f};
};

struct Joint {
    std::string name;
    int32_t parent = -1;           // < this joint's index, or -1 for a root
    glm::mat4 inverse_bind{1.0f};  // mesh space -> the joint's space at bind time (glTF default: identity)
    glm::mat4 root_parent{1.0f};   // roots only: the fixed transform of what lies above the skeleton
    JointPose rest;                // the pose when no channel animates it
};

enum class ChannelPath : uint8_t { Translation, Rotation, Scale };
enum class Interpolation : uint8_t { Linear, Step, CubicSpline };

// One animated property of one joint (a glTF channel with its sampler).
struct AnimationChannel {
    uint32_t joint = 0;
    ChannelPath path = ChannelPath::Translation;
    Interpolation interpolation = Interpolation::Linear;
    std::vector<float> times;  // seconds, strictly increasing, at least one
    // Per key: xyz (w unused) for translation and scale, a quaternion (x, y, z, w) for
    // rotation. CubicSpline stores three per key: in-tangent, value, out-tangent.
    std::vector<glm::vec4> values;
};

struct Animation {
    std::string name;  // "walk", "idle", ... (the crowd picks walk cycles by name)
    float duration = 0.0f;  // seconds: the last key time of any channel; the clip loops over it
    std::vector<AnimationChannel> channels;
};

struct Character {
    std::string name;
    std::vector<Vertex> vertices;       // bind pose, mesh space
    std::vector<uint32_t> indices;      // 3 per triangle, each < vertices.size()
    std::vector<SkinWeights> skin;      // parallel to vertices
    std::vector<uint32_t> chart;        // parallel to vertices: the patch (UV island) it belongs to
    std::vector<Joint> joints;          // parents before children, at most kMaxJoints
    std::vector<Animation> animations;  // at least one
    uint32_t color = packColor(0.8f, 0.8f, 0.8f);
    // How fast the character moves over the ground while its walk cycle plays at rate 1,
    // mesh units per second (0: it does not walk; the crowd keeps it in place).
    float walk_speed = 0.0f;
};

// Checks what everything downstream relies on; throws InputError("SOURCE: problem") on the
// first violation: triangles with indices in range, finite positions and normals, skin and
// chart parallel to the vertices, joint indices < joints.size(), weights finite, >= 0 and
// summing to one within 1e-3, triangles within one chart, parents before children, finite
// matrices, at least one animation, every channel's joint in range, times strictly increasing
// and finite, the right number of values for its interpolation, finite values.
void validateCharacter(const Character& character, const std::string& source);

}  // namespace tessera
