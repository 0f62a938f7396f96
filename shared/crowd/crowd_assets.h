#pragma once
// Characters prepared for a crowd (dissertation ch. 5.4): each character's mesh simplified into
// LOD prefixes like a static mesh (lod/simplify_mesh.h), its charts kept apart so that no LOD's
// triangle spans a texture seam (the UV-guided rebuild, 5.4.2), its skin weights permuted with
// its vertices (a collapsed vertex takes the weights of the vertex it collapses into, as it takes
// its position), and its skeleton and animations packed for the device (5.4.1): every clip
// sampled kPoseSampleRate times a second, each sample the skinning matrix of every joint.
//
// An instance at animation time t draws sample floor(t * rate) of its clip (looped), so the
// device reads one pose block per instance and the CPU reference is that sample's pose.
// Everything here is plain data in flat arrays, as it travels to the workers
// (crowd/crowd_segment.h).

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "crowd/character.h"
#include "scene/aabb.h"
#include "scene/scene.h"

namespace tessera {

inline constexpr float kPoseSampleRate = 60.0f;  // pose samples per second of every clip
inline constexpr uint32_t kNoAnimation = ~0u;

// One joint's skinning matrix as the device reads it: the top three rows of the 4x4.
struct PoseMatrix {
    glm::vec4 rows[3];
};
static_assert(sizeof(PoseMatrix) == 48);

struct CrowdCharacter {
    uint32_t mesh = 0;             // into the meshes of CrowdAssets::scene (and of the run's scene, offset)
    uint32_t joints = 0;
    uint32_t first_skin = 0;       // into skin: the weights of the mesh's vertices, in the mesh's order
    uint32_t first_animation = 0;  // into animations
    uint32_t animations = 0;
    uint32_t walk = kNoAnimation;  // the walk cycle (of its animations), or none
    uint32_t idle = kNoAnimation;  // the idle clip, or none
    uint32_t color = 0;
    // Mesh units per second at rate 1 (a character that gives none but has a walk clip: 0.55 of
    // its size per cycle); 0: it keeps its place.
    float walk_speed = 0.0f;
    // Of the box every clip's every pose lies in, skinned mesh units: its height, its largest
    // side and its lowest y (where its feet are).
    float height = 0.0f;
    float extent = 0.0f;
    float base = 0.0f;
};

struct CrowdAnimation {
    uint32_t first_pose = 0;  // sample s, joint j: poses[first_pose + s * joints + j]
    uint32_t samples = 1;     // at least one
    float duration = 0.0f;    // seconds (0: a still pose)
    uint32_t reserved = 0;
    Aabb bounds;              // mesh space: every vertex of the mesh at every sample
};

// Read-only view of prepared assets; what the crowd segment holds.
struct CrowdAssetsView {
    std::span<const CrowdCharacter> characters;
    std::span<const CrowdAnimation> animations;
    std::span<const SkinWeights> skin;
    std::span<const PoseMatrix> poses;

    bool empty() const { return characters.empty(); }
};

struct CrowdAssets {
    Scene scene;  // the characters' meshes with their LOD arrays; no objects
    std::vector<std::string> names;
    std::vector<CrowdCharacter> characters;
    std::vector<CrowdAnimation> animations;
    std::vector<SkinWeights> skin;  // parallel to scene.vertices
    std::vector<uint32_t> chart;    // parallel to scene.vertices: the chart (seam side) of each
    std::vector<PoseMatrix> poses;

    CrowdAssetsView view() const { return {characters, animations, skin, poses}; }
};

// Prepares `characters` (each valid: validateCharacter) in their order. Throws InputError
// naming a character whose mesh preprocessing cannot take.
CrowdAssets prepareCrowdAssets(std::span<const Character> characters);

// The sample of `animation` an instance at animation time `time` seconds draws.
uint32_t poseSample(const CrowdAnimation& animation, double time);

// The 4x4 skinning matrix of a pose block entry.
glm::mat4 toMat4(const PoseMatrix& m);

// Checks a view that came from another process against the scene's `meshes`: every index and
// count in range (a character's mesh, its weights as many as the mesh's vertices, joint indices
// below its joint count, its clips' pose blocks inside the poses), finite weights, poses and
// bounds. Throws std::runtime_error naming the problem.
void validateCrowdAssets(const CrowdAssetsView& assets, std::span<const Mesh> meshes);

}  // namespace tessera
