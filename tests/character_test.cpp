// The built-in procedural characters (crowd/procedural_characters.h): valid, within their
// budgets, deterministic, seamed, looping, and moving as a walk and an idle should.

#include "crowd/procedural_characters.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstring>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "crowd/animation.h"
#include "crowd/character.h"
#include "util/error.h"

namespace tessera {
namespace {

const std::vector<Character>& builtIns()
{
    static const std::vector<Character> characters = [] {
        std::vector<Character> all;
        for (std::string_view name : proceduralCharacterNames()) all.push_back(makeProceduralCharacter(name));
        return all;
    }();
    return characters;
}

uint32_t clipIndex(const Character& c, std::string_view name)
{
    for (uint32_t i = 0; i < c.animations.size(); ++i)
        if (c.animations[i].name == name) return i;
    ADD_FAILURE() << c.name << " has no clip " << name;
    return 0;
}

struct Box {
    glm::vec3 lo{INFINITY};
    glm::vec3 hi{-INFINITY};

    void add(glm::vec3 p) { lo = glm::min(lo, p), hi = glm::max(hi, p); }
    float diagonal() const { return glm::length(hi - lo); }
};

Box boxOf(const std::vector<Vertex>& vertices)
{
    Box box;
    for (const Vertex& v : vertices) box.add(v.position);
    return box;
}

std::vector<glm::mat4> matricesAt(const Character& c, uint32_t clip, float time)
{
    std::vector<JointPose> pose;
    evaluatePose(c, clip, time, pose);
    std::vector<glm::mat4> matrices;
    skinningMatrices(c, pose, matrices);
    return matrices;
}

std::vector<Vertex> skinnedAt(const Character& c, uint32_t clip, float time)
{
    std::vector<glm::mat4> matrices = matricesAt(c, clip, time);
    std::vector<Vertex> out(c.vertices.size());
    for (size_t v = 0; v < out.size(); ++v) out[v] = skinVertex(c.vertices[v], c.skin[v], matrices);
    return out;
}

// The furthest any vertex gets from where it is at the clip's start, over `samples` times.
float largestMotion(const Character& c, uint32_t clip, uint32_t samples = 16)
{
    float duration = c.animations[clip].duration;
    std::vector<Vertex> start = skinnedAt(c, clip, 0.0f);
    float largest = 0.0f;
    for (uint32_t s = 1; s < samples; ++s) {
        std::vector<Vertex> now = skinnedAt(c, clip, duration * float(s) / float(samples));
        for (size_t v = 0; v < now.size(); ++v) largest = std::max(largest, glm::distance(now[v].position, start[v].position));
    }
    return largest;
}

TEST(ProceduralCharacters, NamesComeInTheirFixedOrder)
{
    std::vector<std::string_view> names(proceduralCharacterNames().begin(), proceduralCharacterNames().end());
    EXPECT_EQ(names, (std::vector<std::string_view>{"biped", "quadruped", "spider", "winged", "serpent"}));
    for (size_t i = 0; i < names.size(); ++i) EXPECT_EQ(builtIns()[i].name, names[i]);
}

TEST(ProceduralCharacters, UnknownNameThrowsListingTheKnownOnes)
{
    try {
        makeProceduralCharacter("dragon");
        FAIL() << "no InputError";
    } catch (const InputError& e) {
        std::string message = e.what();
        EXPECT_NE(message.find("dragon"), std::string::npos) << message;
        for (std::string_view name : proceduralCharacterNames()) EXPECT_NE(message.find(name), std::string::npos) << message;
    }
    EXPECT_THROW(makeProceduralCharacter(""), InputError);
    EXPECT_THROW(makeProceduralCharacter("Biped"), InputError);
}

TEST(ProceduralCharacters, EveryCharacterIsValid)
{
    for (const Character& c : builtIns()) EXPECT_NO_THROW(validateCharacter(c, "built-in")) << c.name;
}

TEST(ProceduralCharacters, BudgetsClipsAndSpeeds)
{
    std::set<uint32_t> colors;
    for (const Character& c : builtIns()) {
        size_t triangles = c.indices.size() / 3;
        EXPECT_GE(triangles, 4000u) << c.name;
        EXPECT_LE(triangles, 8000u) << c.name;
        EXPECT_GE(c.joints.size(), 30u) << c.name;
        EXPECT_LE(c.joints.size(), 70u) << c.name;
        EXPECT_GT(c.walk_speed, 0.0f) << c.name;
        EXPECT_LT(c.walk_speed, 3.0f) << c.name;
        std::set<std::string> names;
        for (const Animation& a : c.animations) {
            names.insert(a.name);
            EXPECT_GE(a.duration, 0.8f) << c.name << " " << a.name;
            EXPECT_LE(a.duration, 2.0f) << c.name << " " << a.name;
            // One channel per joint and property: a second would silently override the first.
            std::set<std::pair<uint32_t, ChannelPath>> targets;
            for (const AnimationChannel& ch : a.channels)
                EXPECT_TRUE(targets.insert({ch.joint, ch.path}).second) << c.name << " " << a.name << " joint " << ch.joint;
        }
        EXPECT_TRUE(names.count("walk")) << c.name;
        EXPECT_TRUE(names.count("idle")) << c.name;
        colors.insert(c.color);
    }
    EXPECT_EQ(colors.size(), builtIns().size()) << "each character its own colour";
}

TEST(ProceduralCharacters, StandOnTheGroundAtARealScale)
{
    // Extents of the bind pose in metres: width (x), height (y), length (z).
    const std::map<std::string, std::pair<glm::vec3, glm::vec3>> expected = {
        {"biped", {{0.4f, 1.7f, 0.2f}, {0.8f, 1.9f, 0.5f}}},
        {"quadruped", {{0.3f, 1.0f, 1.5f}, {0.6f, 1.6f, 2.5f}}},
        {"spider", {{0.6f, 0.35f, 0.6f}, {1.2f, 0.7f, 1.2f}}},
        {"winged", {{2.5f, 1.0f, 1.4f}, {3.5f, 1.6f, 2.4f}}},
        {"serpent", {{0.15f, 0.12f, 3.0f}, {0.5f, 0.3f, 4.0f}}},
    };
    for (const Character& c : builtIns()) {
        Box box = boxOf(c.vertices);
        EXPECT_EQ(box.lo.y, 0.0f) << c.name;
        glm::vec3 size = box.hi - box.lo;
        auto [lo, hi] = expected.at(c.name);
        for (int axis = 0; axis < 3; ++axis) {
            EXPECT_GE(size[axis], lo[axis]) << c.name << " axis " << axis;
            EXPECT_LE(size[axis], hi[axis]) << c.name << " axis " << axis;
        }
        EXPECT_NEAR(box.lo.x, -box.hi.x, 1e-3f) << c.name << " is left-right symmetric";
    }
}

TEST(ProceduralCharacters, BindPoseIsTheRestPose)
{
    for (const Character& c : builtIns()) {
        std::vector<JointPose> rest;
        for (size_t j = 0; j < c.joints.size(); ++j) {
            EXPECT_LT(c.joints[j].parent, int32_t(j)) << c.name;
            rest.push_back(c.joints[j].rest);
        }
        std::vector<glm::mat4> matrices;
        skinningMatrices(c, rest, matrices);
        for (size_t j = 0; j < matrices.size(); ++j)
            for (int col = 0; col < 4; ++col)
                for (int row = 0; row < 4; ++row)
                    EXPECT_NEAR(matrices[j][col][row], col == row ? 1.0f : 0.0f, 1e-5f) << c.name << " joint " << j;
    }
}

TEST(ProceduralCharacters, MeshesAreClean)
{
    for (const Character& c : builtIns()) {
        for (size_t v = 0; v < c.vertices.size(); ++v) {
            EXPECT_NEAR(glm::length(c.vertices[v].normal), 1.0f, 1e-4f) << c.name << " vertex " << v;
            const SkinWeights& s = c.skin[v];
            double sum = 0.0;
            for (uint32_t k = 0; k < kMaxJointInfluences; ++k) {
                EXPECT_GE(s.weights[k], 0.0f);
                if (s.weights[k] == 0.0f) {
                    EXPECT_EQ(s.joints[k], 0u) << c.name << " vertex " << v << " slot " << k;
                }
                sum += s.weights[k];
            }
            EXPECT_NEAR(sum, 1.0, 1e-6) << c.name << " vertex " << v;
        }
        size_t inward = 0;
        for (size_t t = 0; t < c.indices.size(); t += 3) {
            const Vertex& a = c.vertices[c.indices[t]];
            const Vertex& b = c.vertices[c.indices[t + 1]];
            const Vertex& d = c.vertices[c.indices[t + 2]];
            ASSERT_TRUE(a.position != b.position && b.position != d.position && d.position != a.position)
                << c.name << " triangle " << t / 3 << " is degenerate";
            glm::vec3 face = glm::cross(b.position - a.position, d.position - a.position);
            ASSERT_GT(glm::length(face), 0.0f) << c.name << " triangle " << t / 3;
            if (glm::dot(face, a.normal + b.normal + d.normal) <= 0.0f) ++inward;
        }
        EXPECT_EQ(inward, 0u) << c.name << ": triangles must wind counter-clockwise around outward normals";
    }
}

TEST(ProceduralCharacters, SetUsesEveryInterpolation)
{
    std::set<Interpolation> used;
    for (const Character& c : builtIns())
        for (const Animation& a : c.animations)
            for (const AnimationChannel& ch : a.channels) {
                used.insert(ch.interpolation);
                if (ch.path == ChannelPath::Rotation) {
                    size_t per_key = ch.interpolation == Interpolation::CubicSpline ? 3 : 1;
                    for (size_t k = 0; k < ch.times.size(); ++k)
                        EXPECT_NEAR(glm::length(ch.values[per_key * k + per_key / 2]), 1.0f, 1e-5f) << c.name << " " << a.name;
                }
            }
    EXPECT_EQ(used, (std::set<Interpolation>{Interpolation::Linear, Interpolation::Step, Interpolation::CubicSpline}));
}

template <typename T>
bool sameBytes(const std::vector<T>& a, const std::vector<T>& b)
{
    return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0;
}

TEST(ProceduralCharacters, EqualBytesOnEveryCall)
{
    for (std::string_view name : proceduralCharacterNames()) {
        Character a = makeProceduralCharacter(name), b = makeProceduralCharacter(name);
        EXPECT_TRUE(sameBytes(a.vertices, b.vertices)) << name;
        EXPECT_TRUE(sameBytes(a.indices, b.indices)) << name;
        EXPECT_TRUE(sameBytes(a.skin, b.skin)) << name;
        EXPECT_TRUE(sameBytes(a.chart, b.chart)) << name;
        ASSERT_EQ(a.animations.size(), b.animations.size());
        for (size_t i = 0; i < a.animations.size(); ++i) {
            ASSERT_EQ(a.animations[i].channels.size(), b.animations[i].channels.size());
            for (size_t k = 0; k < a.animations[i].channels.size(); ++k) {
                EXPECT_TRUE(sameBytes(a.animations[i].channels[k].times, b.animations[i].channels[k].times)) << name;
                EXPECT_TRUE(sameBytes(a.animations[i].channels[k].values, b.animations[i].channels[k].values)) << name;
            }
        }
        EXPECT_EQ(a.walk_speed, b.walk_speed);
    }
}

TEST(ProceduralCharacters, SeamsAreWeldedAndCarryEqualWeights)
{
    for (const Character& c : builtIns()) {
        // Vertices with the same position and normal bits, grouped.
        std::map<std::array<uint32_t, 6>, std::vector<uint32_t>> groups;
        for (uint32_t v = 0; v < c.vertices.size(); ++v) groups[std::bit_cast<std::array<uint32_t, 6>>(c.vertices[v])].push_back(v);
        size_t seam_pairs = 0;
        std::set<std::pair<uint32_t, uint32_t>> seamed_charts;
        for (const auto& [key, members] : groups)
            for (size_t i = 0; i < members.size(); ++i)
                for (size_t k = i + 1; k < members.size(); ++k) {
                    uint32_t a = members[i], b = members[k];
                    if (c.chart[a] == c.chart[b]) continue;
                    ++seam_pairs;
                    seamed_charts.insert(std::minmax(c.chart[a], c.chart[b]));
                    EXPECT_EQ(std::memcmp(&c.skin[a], &c.skin[b], sizeof(SkinWeights)), 0)
                        << c.name << ": seam vertices " << a << " and " << b << " are skinned differently";
                }
        // Every limb has its seams: at least four per side, each a whole ring of 8 or more.
        EXPECT_GE(seamed_charts.size(), 6u) << c.name;
        EXPECT_GE(seam_pairs, 8 * seamed_charts.size()) << c.name;
    }
}

TEST(ProceduralCharacters, ClipsLoopSeamlessly)
{
    for (const Character& c : builtIns())
        for (uint32_t clip = 0; clip < c.animations.size(); ++clip) {
            const Animation& a = c.animations[clip];
            for (const AnimationChannel& ch : a.channels) {
                EXPECT_EQ(ch.times.front(), 0.0f) << c.name << " " << a.name;
                EXPECT_EQ(ch.times.back(), a.duration) << c.name << " " << a.name;
                glm::vec4 first = sampleChannel(ch, 0.0f), last = sampleChannel(ch, a.duration);
                EXPECT_LT(glm::distance(first, last), 1e-6f) << c.name << " " << a.name << " joint " << ch.joint;
            }
            std::vector<glm::mat4> start = matricesAt(c, clip, 0.0f), end = matricesAt(c, clip, a.duration);
            std::vector<glm::mat4> almost = matricesAt(c, clip, a.duration * 0.999f);
            for (size_t j = 0; j < start.size(); ++j)
                for (int col = 0; col < 4; ++col) {
                    EXPECT_LT(glm::distance(start[j][col], end[j][col]), 1e-5f) << c.name << " " << a.name << " joint " << j;
                    EXPECT_LT(glm::distance(start[j][col], almost[j][col]), 0.02f) << c.name << " " << a.name << " joint " << j;
                }
        }
}

TEST(ProceduralCharacters, WalkMovesTheBodyMoreThanIdle)
{
    for (const Character& c : builtIns()) {
        float size = boxOf(c.vertices).diagonal();
        float walk = largestMotion(c, clipIndex(c, "walk"));
        float idle = largestMotion(c, clipIndex(c, "idle"));
        EXPECT_GE(walk, 0.05f * size) << c.name;
        EXPECT_GT(idle, 0.002f * size) << c.name;
        EXPECT_LT(idle, walk) << c.name;
    }
}

TEST(ProceduralCharacters, SkinnedPosesStayFiniteAndBounded)
{
    for (const Character& c : builtIns()) {
        Box bind = boxOf(c.vertices);
        float size = bind.diagonal();
        for (uint32_t clip = 0; clip < c.animations.size(); ++clip)
            for (uint32_t s = 0; s < 24; ++s) {
                float time = c.animations[clip].duration * float(s) / 24.0f;
                std::vector<Vertex> posed = skinnedAt(c, clip, time);
                Box box;
                for (const Vertex& v : posed) {
                    ASSERT_TRUE(std::isfinite(v.position.x) && std::isfinite(v.position.y) && std::isfinite(v.position.z) &&
                                std::isfinite(v.normal.x) && std::isfinite(v.normal.y) && std::isfinite(v.normal.z))
                        << c.name;
                    box.add(v.position);
                }
                EXPECT_LE(box.diagonal(), 1.5f * size) << c.name << " " << c.animations[clip].name << " at " << time;
                EXPECT_TRUE(glm::all(glm::greaterThanEqual(box.lo, bind.lo - 0.25f * size)) &&
                            glm::all(glm::lessThanEqual(box.hi, bind.hi + 0.25f * size)))
                    << c.name << " " << c.animations[clip].name << " at " << time << " wanders off its place";
                EXPECT_GT(box.lo.y, -0.05f * size) << c.name << " sinks into the ground";
            }
    }
}

// A planted foot (the lowest vertex) moves backwards at the walk speed while the body stays in
// place: when the crowd moves the character forwards at walk_speed, the foot stands still.
TEST(ProceduralCharacters, PlantedFeetMatchTheWalkSpeed)
{
    for (const Character& c : builtIns()) {
        if (c.name == "serpent") continue;  // it slides along its own body instead of stepping
        uint32_t clip = clipIndex(c, "walk");
        float duration = c.animations[clip].duration;
        constexpr uint32_t kSamples = 40;
        float dt = duration / float(kSamples * 4);
        std::vector<float> speeds;
        for (uint32_t s = 0; s < kSamples; ++s) {
            float t = duration * float(s) / float(kSamples);
            std::vector<Vertex> now = skinnedAt(c, clip, t), next = skinnedAt(c, clip, t + dt);
            size_t lowest = 0;
            for (size_t v = 1; v < now.size(); ++v)
                if (now[v].position.y < now[lowest].position.y) lowest = v;
            speeds.push_back((now[lowest].position.z - next[lowest].position.z) / dt);
        }
        std::sort(speeds.begin(), speeds.end());
        float median = speeds[speeds.size() / 2];
        EXPECT_NEAR(median, c.walk_speed, 0.05f * c.walk_speed) << c.name;
    }
}

}  // namespace
}  // namespace tessera
