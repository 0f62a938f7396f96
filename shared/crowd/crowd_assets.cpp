#include "crowd/crowd_assets.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "crowd/animation.h"
#include "lod/simplify_mesh.h"
#include "util/error.h"

namespace tessera {
namespace {

constexpr float kStrideShare = 0.55f;

PoseMatrix fromMat4(const glm::mat4& m)
{
    PoseMatrix out;
    for (int row = 0; row < 3; ++row) out.rows[row] = glm::vec4(m[0][row], m[1][row], m[2][row], m[3][row]);
    return out;
}

// The mesh simplified into LOD prefixes with its charts as attribute keys, weights and charts
// permuted with the vertices; appended to `assets`.
void addCharacterMesh(const Character& character, CrowdAssets& assets)
{
    std::vector<Vertex> vertices = character.vertices;
    std::vector<uint32_t> indices = character.indices;
    const size_t n = vertices.size();
    std::vector<uint32_t> collapse(n), original(n);
    std::vector<LodStep> steps(n);
    uint32_t coarsest = simplifyMesh(vertices, indices, collapse, steps, character.chart, original);
    Scene& scene = assets.scene;
    uint32_t m = scene.addMesh(vertices, indices);
    scene.meshes[m].min_vertex_count = coarsest;
    scene.collapse_to.insert(scene.collapse_to.end(), collapse.begin(), collapse.end());
    scene.lod_steps.insert(scene.lod_steps.end(), steps.begin(), steps.end());
    for (uint32_t v : original) {
        assets.skin.push_back(character.skin[v]);
        assets.chart.push_back(character.chart[v]);
    }
}

// Samples every clip of `character` into pose blocks, and each sample's skinned bounds.
void addAnimations(const Character& character, uint32_t mesh, CrowdAssets& assets)
{
    const Mesh& m = assets.scene.meshes[mesh];
    std::span<const Vertex> vertices(assets.scene.vertices.data() + m.first_vertex, m.vertex_count);
    std::span<const SkinWeights> skin(assets.skin.data() + m.first_vertex, m.vertex_count);
    std::vector<JointPose> pose;
    std::vector<glm::mat4> matrices;
    for (uint32_t a = 0; a < character.animations.size(); ++a) {
        const Animation& clip = character.animations[a];
        CrowdAnimation out;
        out.first_pose = uint32_t(assets.poses.size());
        out.duration = clip.duration;
        out.samples = std::max(1u, uint32_t(std::ceil(double(clip.duration) * kPoseSampleRate)));
        for (uint32_t s = 0; s < out.samples; ++s) {
            evaluatePose(character, a, sampleTime(s, kPoseSampleRate), pose);
            skinningMatrices(character, pose, matrices);
            // The bounds of what the device draws: the packed rows' matrices.
            for (glm::mat4& joint : matrices) {
                assets.poses.push_back(fromMat4(joint));
                joint = toMat4(assets.poses.back());
            }
            for (size_t v = 0; v < vertices.size(); ++v) out.bounds.extend(skinVertex(vertices[v], skin[v], matrices).position);
        }
        // Rounding of the device's sums: a margin of a millionth of the box.
        glm::vec3 margin = out.bounds.size() * 1e-5f + 1e-6f;
        out.bounds.min -= margin;
        out.bounds.max += margin;
        assets.animations.push_back(out);
    }
}

uint32_t clipNamed(const Character& character, std::string_view word)
{
    for (uint32_t a = 0; a < character.animations.size(); ++a) {
        std::string name = character.animations[a].name;
        std::transform(name.begin(), name.end(), name.begin(), [](unsigned char c) { return char(std::tolower(c)); });
        if (name.find(word) != std::string::npos) return a;
    }
    return kNoAnimation;
}

}  // namespace

glm::mat4 toMat4(const PoseMatrix& m)
{
    glm::mat4 out(1.0f);
    for (int row = 0; row < 3; ++row)
        for (int col = 0; col < 4; ++col) out[col][row] = m.rows[row][col];
    return out;
}

uint32_t poseSample(const CrowdAnimation& animation, double time)
{
    if (!(animation.duration > 0.0f) || !std::isfinite(time)) return 0;
    double t = std::fmod(time, double(animation.duration));
    if (t < 0.0) t += double(animation.duration);
    return std::min(uint32_t(t * double(kPoseSampleRate)), animation.samples - 1);
}

CrowdAssets prepareCrowdAssets(std::span<const Character> characters)
{
    CrowdAssets assets;
    for (const Character& character : characters) {
        CrowdCharacter c;
        c.mesh = uint32_t(assets.scene.meshes.size());
        c.first_skin = uint32_t(assets.skin.size());
        addCharacterMesh(character, assets);
        c.joints = uint32_t(character.joints.size());
        c.first_animation = uint32_t(assets.animations.size());
        c.animations = uint32_t(character.animations.size());
        addAnimations(character, c.mesh, assets);
        c.walk = clipNamed(character, "walk");
        c.idle = clipNamed(character, "idle");
        c.color = character.color;
        c.walk_speed = character.walk_speed;
        // Its size as its clips pose it: a file's skeleton may scale the mesh (an armature at
        // 100x, as assimp writes FBX files), and skinned positions are what is drawn.
        Aabb posed;
        for (uint32_t a = c.first_animation; a < c.first_animation + c.animations; ++a) posed.extend(assets.animations[a].bounds);
        c.height = posed.size().y;
        c.base = posed.min.y;
        glm::vec3 size = posed.size();
        c.extent = std::max({size.x, size.y, size.z});
        // A file says nothing of how fast its walk cycle goes over the ground: a cycle covers
        // about 0.55 of the character's size (a person's 1.1 s cycle, 1.8 m tall: 0.9 m/s).
        if (c.walk_speed == 0.0f && c.walk != kNoAnimation && assets.animations[c.first_animation + c.walk].duration > 0.0f)
            c.walk_speed = kStrideShare * c.extent / assets.animations[c.first_animation + c.walk].duration;
        assets.characters.push_back(c);
        assets.names.push_back(character.name);
        const Mesh& mesh = assets.scene.meshes[c.mesh];
        spdlog::debug("character {}: {} triangles, {} vertices ({} at its coarsest), {} joints, {} clips", character.name,
                      mesh.triangleCount(), mesh.vertex_count, mesh.min_vertex_count, c.joints, c.animations);
    }
    return assets;
}

void validateCrowdAssets(const CrowdAssetsView& assets, std::span<const Mesh> meshes)
{
    auto fail = [](const std::string& what) { throw std::runtime_error("crowd assets: " + what); };
    for (size_t i = 0; i < assets.characters.size(); ++i) {
        const CrowdCharacter& c = assets.characters[i];
        if (c.mesh >= meshes.size()) fail(fmt::format("character {} names mesh {} of {}", i, c.mesh, meshes.size()));
        const Mesh& mesh = meshes[c.mesh];
        if (!rangeInside(c.first_skin, mesh.vertex_count, assets.skin.size()))
            fail(fmt::format("character {}'s weights lie outside the {} weights", i, assets.skin.size()));
        if (c.joints == 0 || c.joints > kMaxJoints) fail(fmt::format("character {} has {} joints", i, c.joints));
        if (c.animations == 0 || !rangeInside(c.first_animation, c.animations, assets.animations.size()))
            fail(fmt::format("character {}'s clips lie outside the {} clips", i, assets.animations.size()));
        if ((c.walk != kNoAnimation && c.walk >= c.animations) || (c.idle != kNoAnimation && c.idle >= c.animations))
            fail(fmt::format("character {} names a clip it does not have", i));
        if (!std::isfinite(c.walk_speed) || c.walk_speed < 0.0f || !std::isfinite(c.height) || !(c.height >= 0.0f) ||
            !std::isfinite(c.base) || !std::isfinite(c.extent) || !(c.extent >= 0.0f))
            fail(fmt::format("character {} has a bad speed or height", i));
        for (uint32_t v = 0; v < mesh.vertex_count; ++v) {
            const SkinWeights& w = assets.skin[c.first_skin + v];
            for (uint32_t k = 0; k < kMaxJointInfluences; ++k)
                if (w.joints[k] >= c.joints || !std::isfinite(w.weights[k]))
                    fail(fmt::format("character {} vertex {} has a bad joint or weight", i, v));
        }
        for (uint32_t a = c.first_animation; a < c.first_animation + c.animations; ++a) {
            const CrowdAnimation& clip = assets.animations[a];
            if (clip.samples == 0 || !rangeInside(clip.first_pose, uint64_t(clip.samples) * c.joints, assets.poses.size()))
                fail(fmt::format("clip {} of character {} lies outside the {} pose matrices", a, i, assets.poses.size()));
            if (!std::isfinite(clip.duration) || clip.duration < 0.0f || clip.bounds.empty() ||
                !std::isfinite(clip.bounds.min.x + clip.bounds.min.y + clip.bounds.min.z + clip.bounds.max.x +
                               clip.bounds.max.y + clip.bounds.max.z))
                fail(fmt::format("clip {} of character {} has a bad duration or bounds", a, i));
        }
    }
    for (const PoseMatrix& m : assets.poses)
        for (const glm::vec4& r : m.rows)
            if (!std::isfinite(r.x + r.y + r.z + r.w)) fail("a pose matrix is not finite");
}

}  // namespace tessera
