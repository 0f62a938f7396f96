// Crowds (dissertation ch. 5): a skinned character's LOD prefixes, seams and weights through
// preprocessing; the crowd's placement from its seed and frame alone; the device's skinning
// against the CPU reference.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <map>
#include <numbers>
#include <set>
#include <tuple>

#include <glm/gtc/matrix_transform.hpp>
#include <gtest/gtest.h>

#include "cache/crowd_cache.h"
#include "crowd/animation.h"
#include "crowd/crowd_assets.h"
#include "crowd/crowd_placement.h"
#include "crowd/crowd_scene.h"
#include "crowd/procedural_characters.h"
#include "loaders/gltf_character.h"
#include "lod/lod_prefix.h"
#include "lod/lod_selection.h"
#include "lod/prepare_lod.h"
#include "renderer.h"
#include "scene/camera.h"
#include "tessera_process.h"

namespace tessera {
namespace {

namespace fs = std::filesystem;

// A tube along y from 0 to 2 bending at its middle: three joints in a chain, the lower and upper
// halves two charts meeting at a seam ring (its vertices twice, equal in everything but chart),
// weights blending across the bend, and a clip that bends it 60 degrees and back.
Character bendingTube()
{
    Character c;
    c.name = "tube";
    constexpr uint32_t kSides = 24, kRings = 12;  // per half
    auto ring_vertex = [&](float y, uint32_t side, uint32_t chart) {
        float a = 2.0f * std::numbers::pi_v<float> * float(side) / float(kSides);
        glm::vec3 n(std::cos(a), 0.0f, std::sin(a));
        c.vertices.push_back({glm::vec3(0.2f * n.x, y, 0.2f * n.z), n});
        // Blend from the lower bone to the upper over y in [0.7, 1.3].
        float t = std::clamp((y - 0.7f) / 0.6f, 0.0f, 1.0f);
        SkinWeights w;
        w.joints[0] = 0, w.joints[1] = 1;
        w.weights[0] = 1.0f - t, w.weights[1] = t;
        if (w.weights[0] == 0.0f) w.joints[0] = 0;
        c.skin.push_back(w);
        c.chart.push_back(chart);
    };
    for (uint32_t half = 0; half < 2; ++half) {
        uint32_t first = uint32_t(c.vertices.size());
        for (uint32_t r = 0; r <= kRings; ++r)
            for (uint32_t s = 0; s < kSides; ++s) ring_vertex(float(half) + float(r) / float(kRings), s, half);
        for (uint32_t r = 0; r < kRings; ++r)
            for (uint32_t s = 0; s < kSides; ++s) {
                uint32_t a = first + r * kSides + s, b = first + r * kSides + (s + 1) % kSides;
                uint32_t d = a + kSides, e = b + kSides;
                c.indices.insert(c.indices.end(), {a, d, b, b, d, e});
            }
    }
    for (int j = 0; j < 3; ++j) {
        Joint joint;
        joint.name = "joint" + std::to_string(j);
        joint.parent = j - 1;
        joint.rest.translation = glm::vec3(0.0f, j == 0 ? 0.0f : 1.0f, 0.0f);
        joint.inverse_bind = glm::translate(glm::mat4(1.0f), glm::vec3(0.0f, -float(j), 0.0f));
        c.joints.push_back(joint);
    }
    Animation bend;
    bend.name = "walk";
    bend.duration = 1.0f;
    AnimationChannel rotation;
    rotation.joint = 1;
    rotation.path = ChannelPath::Rotation;
    for (int k = 0; k <= 4; ++k) {
        float angle = glm::radians(60.0f) * std::sin(std::numbers::pi_v<float> * float(k) / 4.0f);
        glm::quat q = glm::angleAxis(angle, glm::vec3(0.0f, 0.0f, 1.0f));
        rotation.times.push_back(float(k) * 0.25f);
        rotation.values.push_back(glm::vec4(q.x, q.y, q.z, q.w));
    }
    bend.channels.push_back(rotation);
    c.animations.push_back(bend);
    c.walk_speed = 1.0f;
    c.color = packColor(0.8f, 0.3f, 0.2f);
    validateCharacter(c, "tube");
    return c;
}

// The LOD with vNum vertices of `mesh` (assets' own scene) as triangles of vertex indices.
std::vector<uint32_t> lodOf(const CrowdAssets& assets, uint32_t mesh, uint32_t vnum)
{
    return lodIndices(assets.scene.view(), assets.scene.meshes[mesh], vnum);
}

void expectValidSkinnedPrefixes(const CrowdAssets& assets, uint32_t character)
{
    const Mesh& mesh = assets.scene.meshes[assets.characters[character].mesh];
    ASSERT_GE(mesh.min_vertex_count, 1u);
    ASSERT_LT(mesh.min_vertex_count, mesh.vertex_count) << "nothing was simplified";
    for (uint32_t vnum = mesh.min_vertex_count; vnum <= mesh.vertex_count; ++vnum) {
        std::vector<uint32_t> lod = lodOf(assets, assets.characters[character].mesh, vnum);
        for (size_t t = 0; t < lod.size(); t += 3) {
            ASSERT_TRUE(lod[t] < vnum && lod[t + 1] < vnum && lod[t + 2] < vnum) << "vNum " << vnum;
            ASSERT_TRUE(lod[t] != lod[t + 1] && lod[t + 1] != lod[t + 2] && lod[t] != lod[t + 2]) << "vNum " << vnum;
            const uint32_t* chart = assets.chart.data() + mesh.first_vertex;
            ASSERT_TRUE(chart[lod[t]] == chart[lod[t + 1]] && chart[lod[t]] == chart[lod[t + 2]])
                << "vNum " << vnum << ": triangle " << t / 3 << " spans a seam";
        }
    }
}

TEST(CrowdAssets, EveryLodPrefixOfASkinnedMeshIsValidAndNoTriangleSpansASeam)
{
    CrowdAssets assets = prepareCrowdAssets(std::vector<Character>{bendingTube()});
    expectValidSkinnedPrefixes(assets, 0);
}

// The built-in characters and a real one, converted by assimp and again through Blender, every vNum of each.
TEST(CrowdAssets, TheBuiltInCharactersAndAFilesKeepValidPrefixesAndTheirSeams)
{
    std::vector<Character> characters;
    for (std::string_view name : proceduralCharacterNames()) characters.push_back(makeProceduralCharacter(name));
    characters.push_back(loadGltfCharacter(fs::path(TESSERA_TEST_DATA) / "characters" / "wuson.glb"));
    characters.push_back(loadGltfCharacter(fs::path(TESSERA_TEST_DATA) / "characters" / "wuson-blender.glb"));
    CrowdAssets assets = prepareCrowdAssets(characters);
    for (uint32_t c = 0; c < assets.characters.size(); ++c) {
        SCOPED_TRACE(assets.names[c]);
        expectValidSkinnedPrefixes(assets, c);
        const Mesh& mesh = assets.scene.meshes[assets.characters[c].mesh];
        // The seams leave room to simplify: the coarsest LOD keeps under a quarter of the
        // triangles (a tenth or less for all but the Blender export, whose seams are many more).
        EXPECT_LT(lodOf(assets, assets.characters[c].mesh, mesh.min_vertex_count).size() / 3, mesh.triangleCount() / 4);
    }
}

TEST(CrowdAssets, WeightsAndChartsTravelWithTheirVertices)
{
    Character tube = bendingTube();
    CrowdAssets assets = prepareCrowdAssets(std::vector<Character>{tube});
    const Mesh& mesh = assets.scene.meshes[0];
    ASSERT_EQ(mesh.vertex_count, tube.vertices.size());
    // (position, normal, chart) names a vertex of the tube uniquely.
    using Key = std::tuple<float, float, float, float, float, float, uint32_t>;
    std::map<Key, uint32_t> original;
    auto key = [](const Vertex& v, uint32_t chart) {
        return Key{v.position.x, v.position.y, v.position.z, v.normal.x, v.normal.y, v.normal.z, chart};
    };
    for (uint32_t v = 0; v < tube.vertices.size(); ++v) original[key(tube.vertices[v], tube.chart[v])] = v;
    ASSERT_EQ(original.size(), tube.vertices.size());
    uint32_t seam_copies = 0;
    for (uint32_t v = 0; v < mesh.vertex_count; ++v) {
        const Vertex& vertex = assets.scene.vertices[mesh.first_vertex + v];
        auto found = original.find(key(vertex, assets.chart[v]));
        ASSERT_NE(found, original.end()) << "vertex " << v << " is not one of the input's";
        EXPECT_EQ(std::memcmp(&assets.skin[v], &tube.skin[found->second], sizeof(SkinWeights)), 0) << "vertex " << v;
        seam_copies += vertex.position.y == 1.0f;
    }
    EXPECT_EQ(seam_copies, 2u * 24u) << "the seam ring keeps a vertex per side";
}

TEST(CrowdAssets, EveryPoseSampleLiesInsideItsClipsBounds)
{
    Character tube = bendingTube();
    CrowdAssets assets = prepareCrowdAssets(std::vector<Character>{tube});
    const CrowdAnimation& clip = assets.animations[0];
    EXPECT_EQ(clip.samples, uint32_t(kPoseSampleRate));
    const Mesh& mesh = assets.scene.meshes[0];
    std::vector<glm::mat4> matrices(tube.joints.size());
    float reach = 0.0f;
    for (uint32_t s = 0; s < clip.samples; ++s) {
        for (uint32_t j = 0; j < matrices.size(); ++j) matrices[j] = toMat4(assets.poses[clip.first_pose + s * 3 + j]);
        for (uint32_t v = 0; v < mesh.vertex_count; ++v) {
            glm::vec3 p = skinVertex(assets.scene.vertices[v], assets.skin[v], matrices).position;
            EXPECT_TRUE(glm::all(glm::greaterThanEqual(p, clip.bounds.min)) && glm::all(glm::lessThanEqual(p, clip.bounds.max)));
            reach = std::max(reach, -p.x);
        }
    }
    EXPECT_GT(reach, 0.5f) << "the bend swings the upper half out to the side";
}

TEST(Animation, InterpolationModesFollowGltf)
{
    AnimationChannel channel;
    channel.times = {0.0f, 1.0f, 3.0f};
    channel.values = {glm::vec4(0.0f), glm::vec4(2.0f, 4.0f, 6.0f, 0.0f), glm::vec4(4.0f, 0.0f, 6.0f, 0.0f)};
    channel.interpolation = Interpolation::Linear;
    EXPECT_EQ(sampleChannel(channel, 0.5f), glm::vec4(1.0f, 2.0f, 3.0f, 0.0f));
    EXPECT_EQ(sampleChannel(channel, 2.0f), glm::vec4(3.0f, 2.0f, 6.0f, 0.0f));
    EXPECT_EQ(sampleChannel(channel, -1.0f), glm::vec4(0.0f));
    EXPECT_EQ(sampleChannel(channel, 9.0f), channel.values[2]);
    channel.interpolation = Interpolation::Step;
    EXPECT_EQ(sampleChannel(channel, 2.9f), channel.values[1]);
    // Cubic spline with zero tangents eases: a quarter of the way in time is 5/32 of the way.
    channel.interpolation = Interpolation::CubicSpline;
    channel.times = {0.0f, 1.0f};
    channel.values = {glm::vec4(0.0f), glm::vec4(0.0f), glm::vec4(0.0f), glm::vec4(0.0f), glm::vec4(32.0f), glm::vec4(0.0f)};
    EXPECT_FLOAT_EQ(sampleChannel(channel, 0.25f).x, 5.0f);
    // Rotations: spherical on the shorter arc, so halfway between 0 and 90 degrees is 45.
    channel.interpolation = Interpolation::Linear;
    channel.path = ChannelPath::Rotation;
    glm::quat q90 = glm::angleAxis(glm::radians(90.0f), glm::vec3(0.0f, 1.0f, 0.0f));
    channel.values = {glm::vec4(0.0f, 0.0f, 0.0f, 1.0f), -glm::vec4(q90.x, q90.y, q90.z, q90.w)};
    glm::vec4 half = sampleChannel(channel, 0.5f);
    glm::quat q45 = glm::angleAxis(glm::radians(45.0f), glm::vec3(0.0f, 1.0f, 0.0f));
    EXPECT_NEAR(std::abs(glm::dot(glm::quat(half.w, half.x, half.y, half.z), q45)), 1.0f, 1e-6f);
}

CrowdSpec squareCrowd(uint32_t count, uint64_t seed)
{
    CrowdSpec spec;
    spec.count = count;
    spec.seed = seed;
    spec.area_min = glm::vec2(-40.0f);
    spec.area_max = glm::vec2(40.0f);
    return spec;
}

TEST(Crowd, EveryInstanceAtFrameFFollowsFromTheSeedAndFAlone)
{
    CrowdAssets assets = prepareCrowdAssets(std::vector<Character>{bendingTube(), bendingTube()});
    auto snapshot = [&](const Crowd& crowd, uint64_t frame) {
        std::vector<Object> objects(crowd.size());
        std::vector<uint32_t> poses(crowd.size());
        crowd.place(frame, objects, poses);
        std::vector<std::byte> bytes(objects.size() * sizeof(Object) + poses.size() * 4);
        std::memcpy(bytes.data(), objects.data(), objects.size() * sizeof(Object));
        std::memcpy(bytes.data() + objects.size() * sizeof(Object), poses.data(), poses.size() * 4);
        return bytes;
    };
    Crowd a(squareCrowd(500, 7), assets.view());
    for (uint64_t frame : {0ull, 1ull, 37ull, 1199ull, 100000ull}) {
        Crowd b(squareCrowd(500, 7), assets.view());
        snapshot(b, 3);  // what it placed before does not matter
        EXPECT_EQ(snapshot(a, frame), snapshot(b, frame)) << "frame " << frame;
    }
    EXPECT_NE(snapshot(a, 5), snapshot(Crowd(squareCrowd(500, 8), assets.view()), 5)) << "another seed, another crowd";
    EXPECT_NE(snapshot(a, 5), snapshot(a, 6)) << "the crowd moves";
    // Every instance on the ground, inside the area, on its clip's pose blocks.
    std::vector<Object> objects(a.size());
    std::vector<uint32_t> poses(a.size());
    for (uint64_t frame = 0; frame < 300; frame += 7) {
        a.place(frame, objects, poses);
        for (uint32_t i = 0; i < a.size(); ++i) {
            glm::vec3 at(objects[i].transform[3]);
            ASSERT_TRUE(at.x >= -40.0f && at.x <= 40.0f && at.z >= -40.0f && at.z <= 40.0f) << "instance " << i;
            const CrowdAnimation& clip = assets.animations[a.plan(i).clip];
            ASSERT_GE(poses[i], clip.first_pose);
            ASSERT_LT(poses[i], clip.first_pose + clip.samples * 3);
            ASSERT_EQ((poses[i] - clip.first_pose) % 3, 0u);
        }
    }
}

TEST(Crowd, WalkersMoveAtTheirWalkSpeed)
{
    CrowdAssets assets = prepareCrowdAssets(std::vector<Character>{bendingTube()});
    Crowd crowd(squareCrowd(200, 3), assets.view());
    uint32_t walkers = 0;
    for (uint32_t i = 0; i < crowd.size(); ++i) {
        const InstancePlan& p = crowd.plan(i);
        glm::vec3 a(crowd.transformAt(i, 10)[3]), b(crowd.transformAt(i, 11)[3]);
        float moved = glm::length(b - a) / float(kCrowdFrameSeconds);
        if (!p.walking) {
            EXPECT_EQ(moved, 0.0f);
            continue;
        }
        ++walkers;
        EXPECT_NEAR(moved, p.scale * p.rate * 1.0f, 0.01f) << "instance " << i;
        // Facing where it goes: the character's front (+Z in mesh space) along its step.
        glm::vec3 front = glm::normalize(glm::vec3(crowd.transformAt(i, 10)[2]));
        EXPECT_GT(glm::dot(glm::normalize(b - a), front), 0.99f) << "instance " << i;
    }
    EXPECT_GT(walkers, 100u);
}

TEST(CrowdCache, ReadsBackWhatItWroteAndRefusesEveryDamagedCopy)
{
    std::vector<Character> characters{bendingTube(), makeProceduralCharacter("spider")};
    CrowdAssets assets = prepareCrowdAssets(characters);
    const uint64_t hash = charactersHash(characters);
    ScopedTempDir dir("crowd-cache");
    fs::path file = crowdCachePath(dir.path(), hash);
    std::string problem;
    EXPECT_FALSE(readCrowdCache(file, hash, problem));
    EXPECT_TRUE(problem.empty()) << "a missing cache is no problem";
    ASSERT_TRUE(writeCrowdCache(file, hash, assets, problem)) << problem;
    std::optional<CrowdAssets> back = readCrowdCache(file, hash, problem);
    ASSERT_TRUE(back) << problem;
    EXPECT_EQ(back->names, assets.names);
    auto same = [](const auto& a, const auto& b) {
        return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(a[0])) == 0;
    };
    EXPECT_TRUE(same(back->skin, assets.skin) && same(back->poses, assets.poses) && same(back->chart, assets.chart));
    EXPECT_TRUE(same(back->scene.vertices, assets.scene.vertices) && same(back->scene.indices, assets.scene.indices) &&
                same(back->scene.collapse_to, assets.scene.collapse_to) && same(back->scene.lod_steps, assets.scene.lod_steps));
    EXPECT_FALSE(readCrowdCache(file, hash + 1, problem)) << "made from other characters";
    EXPECT_NE(charactersHash(std::vector<Character>{bendingTube()}), hash);

    std::string bytes = slurp(file);
    std::mt19937 random(5);
    for (int trial = 0; trial < 64; ++trial) {
        std::string damaged = bytes;
        if (trial % 2) damaged.resize(random() % bytes.size());
        else damaged[random() % bytes.size()] ^= char(1 + random() % 255);
        std::ofstream(file, std::ios::binary | std::ios::trunc).write(damaged.data(), std::streamsize(damaged.size()));
        EXPECT_FALSE(readCrowdCache(file, hash, problem)) << "trial " << trial;
        EXPECT_FALSE(problem.empty());
    }
}

// A flat ground with a LOD, under a crowd of tubes, seen from above at an angle.
struct CrowdRig {
    Scene ground;
    CrowdAssets assets;
    std::vector<CrowdCharacter> characters;  // meshes as the combined scene numbers them
    Scene combined;
};

Scene groundScene(float size)
{
    Scene scene;
    std::vector<Vertex> v;
    std::vector<uint32_t> idx;
    constexpr uint32_t kCells = 8;
    for (uint32_t z = 0; z <= kCells; ++z)
        for (uint32_t x = 0; x <= kCells; ++x)
            v.push_back({glm::vec3(size * (float(x) / kCells - 0.5f), 0.0f, size * (float(z) / kCells - 0.5f)), glm::vec3(0, 1, 0)});
    for (uint32_t z = 0; z < kCells; ++z)
        for (uint32_t x = 0; x < kCells; ++x) {
            uint32_t a = z * (kCells + 1) + x;
            idx.insert(idx.end(), {a, a + kCells + 1, a + 1, a + 1, a + kCells + 1, a + kCells + 2});
        }
    scene.addObject(scene.addMesh(v, idx), glm::mat4(1.0f), packColor(0.4f, 0.5f, 0.3f));
    prepareLod(scene, 1);
    scene.buildHierarchy();
    return scene;
}

TEST(CrowdRender, DeviceSkinningMatchesTheCpuReference)
{
    Scene scene = groundScene(80.0f);
    CrowdAssets assets = prepareCrowdAssets(std::vector<Character>{bendingTube()});
    // The characters' meshes after the ground's, as the scene segment holds them.
    Scene combined = scene;
    std::vector<CrowdCharacter> characters = assets.characters;
    for (CrowdCharacter& c : characters) {
        const Mesh& m = assets.scene.meshes[c.mesh];
        c.mesh = combined.addMesh(std::span(assets.scene.vertices).subspan(m.first_vertex, m.vertex_count),
                                  std::span(assets.scene.indices).subspan(m.first_index, m.index_count));
        combined.meshes[c.mesh].min_vertex_count = m.min_vertex_count;
        combined.collapse_to.insert(combined.collapse_to.end(), assets.scene.collapse_to.begin() + long(m.first_vertex),
                                    assets.scene.collapse_to.begin() + long(m.first_vertex + m.vertex_count));
        combined.lod_steps.insert(combined.lod_steps.end(), assets.scene.lod_steps.begin() + long(m.first_vertex),
                                  assets.scene.lod_steps.begin() + long(m.first_vertex + m.vertex_count));
    }
    CrowdAssetsView view = assets.view();
    view.characters = characters;
    CrowdScene crowd(combined.view(), squareCrowd(60, 11), view);
    Camera camera{glm::vec3(0.0f, 30.0f, 45.0f), glm::vec3(0.0f)};

    Renderer renderer(RendererOptions{});
    renderer.setScene(crowd.view());
    renderer.setCrowd(crowd.assets(), crowd.poseFirst());
    ThreadPool pool(1);
    LodSelection lod;
    float diagonal = assets.scene.meshes[0].bounds.diagonal();
    for (uint64_t frame : {0ull, 13ull}) {
        crowd.place(frame);
        selectLod(crowd.view(), camera, 320, 240, kFullDetail, pool, lod);
        ImageRgba8 image = renderer.render(camera, 320, 240, PixelRect{0, 0, 320, 240}, &lod);
        std::vector<Vertex> skinned = renderer.skinnedVertices();
        // The drawn instances in object order, each its vNum vertices.
        size_t at = 0, instances = 0;
        const size_t first = crowd.view().staticObjects().size();
        std::vector<glm::mat4> matrices(3);
        for (size_t o = first; o < crowd.view().objects.size(); ++o) {
            uint32_t vnum = lod.vertices[o];
            if (vnum == 0) continue;
            ++instances;
            uint32_t pose = crowd.poseFirst()[o - first];
            for (uint32_t j = 0; j < 3; ++j) matrices[j] = toMat4(assets.poses[pose + j]);
            for (uint32_t v = 0; v < vnum; ++v, ++at) {
                ASSERT_LT(at, skinned.size());
                Vertex expected = skinVertex(assets.scene.vertices[v], assets.skin[v], matrices);
                ASSERT_LE(glm::length(skinned[at].position - expected.position), 1e-4f * diagonal) << "instance " << o << " vertex " << v;
                ASSERT_LE(glm::length(skinned[at].normal - expected.normal), 1e-4f) << "instance " << o << " vertex " << v;
            }
        }
        EXPECT_EQ(at, skinned.size());
        EXPECT_GT(instances, 20u) << "frame " << frame << ": the crowd is in view";
        EXPECT_EQ(renderer.validationMessages(), 0u);
    }
}

}  // namespace
}  // namespace tessera
