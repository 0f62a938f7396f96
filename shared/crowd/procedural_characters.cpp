#include "crowd/procedural_characters.h"

#include <array>
#include <cmath>
#include <numbers>

#include <fmt/format.h>

#include "crowd/procedural_body.h"
#include "crowd/procedural_creatures.h"
#include "crowd/procedural_motion.h"
#include "util/error.h"

namespace tessera {
namespace {

constexpr std::array<std::string_view, 5> kNames = {"biped", "quadruped", "spider", "winged", "serpent"};

constexpr std::array<BodySide, 2> kSides = {BodySide::Left, BodySide::Right};
constexpr float kTwoPi = 2.0f * std::numbers::pi_v<float>;

// A person, 1.8 m tall, arms hanging at its sides.
const LimbNode kBipedTorso[] = {
    {"pelvis", {0.0f, 0.98f, 0.0f}, {0.165f, 0.11f}},  {"spine1", {0.0f, 1.10f, -0.005f}, {0.145f, 0.095f}},
    {"spine2", {0.0f, 1.22f, -0.01f}, {0.155f, 0.1f}}, {"chest", {0.0f, 1.34f, -0.01f}, {0.18f, 0.11f}},
    {"", {0.0f, 1.47f, -0.01f}, {0.16f, 0.09f}},
};
const LimbNode kBipedNeck[] = {
    {"neck", {0.0f, 1.45f, -0.01f}, {0.055f, 0.055f}},
    {"head", {0.0f, 1.58f, 0.0f}, {0.05f, 0.05f}},
    {"", {0.0f, 1.62f, 0.005f}, {0.045f, 0.045f}},
};
const LimbNode kBipedClavicle[] = {
    {"clavicle", {0.03f, 1.43f, -0.01f}, {0.045f, 0.045f}},
    {"", {0.17f, 1.43f, -0.01f}, {0.05f, 0.045f}},
};
const LimbNode kBipedArm[] = {
    {"upper_arm", {0.19f, 1.42f, -0.01f}, {0.048f, 0.05f}}, {"forearm", {0.225f, 1.14f, -0.02f}, {0.04f, 0.042f}},
    {"hand", {0.25f, 0.89f, 0.0f}, {0.028f, 0.034f}},       {"fingers", {0.26f, 0.81f, 0.01f}, {0.02f, 0.045f}},
    {"finger_tips", {0.265f, 0.755f, 0.012f}, {0.017f, 0.042f}}, {"", {0.27f, 0.71f, 0.015f}, {0.014f, 0.036f}},
};
const LimbNode kBipedThumb[] = {
    {"thumb", {0.245f, 0.87f, 0.03f}, {0.014f, 0.014f}},
    {"", {0.25f, 0.80f, 0.06f}, {0.011f, 0.011f}},
};
const LimbNode kBipedLeg[] = {
    {"thigh", {0.1f, 0.93f, 0.0f}, {0.085f, 0.09f}},
    {"shin", {0.105f, 0.5f, 0.015f}, {0.055f, 0.06f}},
    {"foot", {0.11f, 0.09f, -0.01f}, {0.04f, 0.042f}},
};
const LimbNode kBipedFoot[] = {
    {"", {0.11f, 0.045f, -0.05f}, {0.042f, 0.045f}},
    {"toe", {0.11f, 0.035f, 0.12f}, {0.045f, 0.035f}},
    {"", {0.11f, 0.03f, 0.19f}, {0.04f, 0.026f}},
};
const LimbShape kBipedTorsoShape{
    .nodes = kBipedTorso, .start_cap = 0.1f, .end_cap = 0.05f, .around = 20, .seam_every = 0, .blend_parent = false};
const LimbShape kBipedNeckShape{.nodes = kBipedNeck, .start_cap = 0.03f, .end_cap = 0.02f};
const LimbShape kBipedClavicleShape{.nodes = kBipedClavicle, .side = kForward, .start_cap = 0.03f, .end_cap = 0.05f};
const LimbShape kBipedArmShape{.nodes = kBipedArm, .start_cap = 0.04f, .end_cap = 0.02f};
const LimbShape kBipedThumbShape{.nodes = kBipedThumb, .start_cap = 0.012f, .end_cap = 0.012f, .around = 8};
const LimbShape kBipedLegShape{.nodes = kBipedLeg, .start_cap = 0.06f, .end_cap = 0.035f, .around = 16};
const LimbShape kBipedFootShape{.nodes = kBipedFoot, .start_cap = 0.035f, .end_cap = 0.025f};

struct BipedRig {
    uint32_t pelvis = 0, spine1 = 0, spine2 = 0, chest = 0, neck = 0, head = 0, jaw = 0;
    std::array<uint32_t, 2> eye{}, upper_arm{}, forearm{}, thigh{}, shin{}, foot{};
};

BipedRig buildBipedBody(CharacterBuilder& b)
{
    BipedRig rig;
    uint32_t root = b.addJoint("root", -1, glm::vec3(0.0f));
    auto torso = b.addLimb(root, kBipedTorsoShape, BodySide::Center);
    rig.pelvis = torso[0];
    rig.spine1 = torso[1];
    rig.spine2 = torso[2];
    rig.chest = torso[3];
    auto neck = b.addLimb(rig.chest, kBipedNeckShape, BodySide::Center);
    rig.neck = neck[0];
    rig.head = neck[1];
    b.addEllipsoid({0.0f, 1.69f, 0.015f}, {0.085f, 0.1f, 0.12f}, kUp, kAcross, rig.head, 20);
    b.addEllipsoid({0.0f, 1.68f, 0.115f}, {0.016f, 0.022f, 0.028f}, kForward, kAcross, rig.head, 8);  // nose
    rig.jaw = b.addJoint("jaw", int32_t(rig.head), {0.0f, 1.62f, 0.03f});
    b.addEllipsoid({0.0f, 1.615f, 0.055f}, {0.06f, 0.035f, 0.055f}, kForward, kAcross, rig.jaw, 12);
    for (size_t s = 0; s < 2; ++s) {
        BodySide side = kSides[s];
        glm::vec3 eye = onSide({0.035f, 1.705f, 0.1f}, side);
        rig.eye[s] = b.addJoint(s == 0 ? "eye_l" : "eye_r", int32_t(rig.head), eye);
        b.addEllipsoid(eye, {0.017f, 0.017f, 0.014f}, kForward, kAcross, rig.eye[s], 8);
        auto clavicle = b.addLimb(rig.chest, kBipedClavicleShape, side);
        auto arm = b.addLimb(clavicle[0], kBipedArmShape, side);
        rig.upper_arm[s] = arm[0];
        rig.forearm[s] = arm[1];
        b.addLimb(arm[2], kBipedThumbShape, side);
        auto leg = b.addLimb(rig.pelvis, kBipedLegShape, side);
        rig.thigh[s] = leg[0];
        rig.shin[s] = leg[1];
        rig.foot[s] = leg[2];
        b.addLimb(rig.foot[s], kBipedFootShape, side);
    }
    return rig;
}

constexpr float kBipedWalkDuration = 1.1f;
constexpr float kBipedStance = 0.6f;
constexpr float kBipedReach = 0.33f;

Animation bipedWalk(const Character& c, const BipedRig& rig)
{
    Animation clip = loopingClip("walk", kBipedWalkDuration);
    std::array<LegGait, 2> legs;
    for (size_t s = 0; s < 2; ++s) {
        float length = glm::distance(bindPosition(c, rig.thigh[s]), bindPosition(c, rig.foot[s]));
        legs[s] = {rig.thigh[s], rig.shin[s], rig.foot[s], length, kBipedReach, 0.75f, 0.5f * float(s)};
        addLegGait(clip, legs[s], kBipedStance);
        // Each arm swings against its leg (back while the leg is forwards), the elbow bending
        // more as it comes forwards; the right half a cycle after the left.
        float delay = 0.5f * float(s) - 0.25f;
        addSway(clip, rig.upper_arm[s], {.axis = kAcross, .amplitude = 0.35f, .delay = delay});
        addSway(clip, rig.forearm[s], {.axis = kAcross, .amplitude = 0.15f, .delay = delay, .offset = -0.35f});
    }
    glm::vec3 pelvis = c.joints[rig.pelvis].rest.translation;
    addTranslationCurve(clip, rig.pelvis, [&](float phase) {
        // The weight over the planted foot, the hips as low as the planted leg's angle asks.
        float shift = 0.025f * std::sin(kTwoPi * (phase + 0.05f));
        return pelvis + glm::vec3(shift, -hipDrop(legs, kBipedStance, phase), 0.0f);
    });
    addSway(clip, rig.spine2, {.axis = kUp, .amplitude = 0.08f, .delay = -0.25f});  // shoulders against the hips
    addSway(clip, rig.head, {.axis = kUp, .amplitude = -0.05f, .delay = -0.25f});
    return clip;
}

Animation bipedIdle(const BipedRig& rig)
{
    Animation clip = loopingClip("idle", 2.0f);
    addBreath(clip, rig.chest, kAcross, -0.03f);
    // Weight from one leg to the other: the hips roll, the legs and the spine stay upright.
    Sway roll{.axis = kForward, .amplitude = 0.035f};
    addSway(clip, rig.pelvis, roll);
    roll.amplitude = -roll.amplitude;
    addSway(clip, rig.spine1, roll);
    // The eyes jump between fixed directions (saccades): held keys.
    const std::array<float, 5> phases = {0.0f, 0.3f, 0.5f, 0.7f, 0.85f};
    const std::array<float, 5> looks = {0.0f, 0.26f, 0.0f, -0.2f, 0.0f};
    for (size_t s = 0; s < 2; ++s) {
        addSway(clip, rig.thigh[s], roll);
        float outwards = s == 0 ? 0.03f : -0.03f;  // arms held a little away from the body
        addSway(clip, rig.upper_arm[s], {.axis = kForward, .amplitude = 0.03f, .delay = 0.1f, .offset = outwards});
        addHeldTurns(clip, rig.eye[s], kUp, phases, looks);
    }
    addSway(clip, rig.head, {.axis = kUp, .amplitude = 0.3f, .delay = 0.1f});
    addSway(clip, rig.neck, {.axis = kAcross, .amplitude = 0.04f, .cycles = 2});
    return clip;
}

Character makeBiped()
{
    CharacterBuilder b;
    BipedRig rig = buildBipedBody(b);
    Character c = b.finish("biped", packColor(0.86f, 0.64f, 0.48f));
    c.animations = {bipedWalk(c, rig), bipedIdle(rig)};
    c.walk_speed = gaitSpeed(2.0f * kBipedReach, kBipedStance, kBipedWalkDuration);
    return c;
}

// A dog-like animal with its shoulder 1 m above the ground.
const LimbNode kQuadrupedTorso[] = {
    {"pelvis", {0.0f, 0.84f, -0.5f}, {0.15f, 0.17f}},  {"spine1", {0.0f, 0.86f, -0.25f}, {0.15f, 0.17f}},
    {"spine2", {0.0f, 0.87f, 0.0f}, {0.155f, 0.18f}},  {"chest", {0.0f, 0.86f, 0.25f}, {0.17f, 0.21f}},
    {"", {0.0f, 0.88f, 0.5f}, {0.15f, 0.19f}},
};
const LimbNode kQuadrupedNeck[] = {
    {"neck1", {0.0f, 0.95f, 0.45f}, {0.09f, 0.1f}},
    {"neck2", {0.0f, 1.1f, 0.6f}, {0.075f, 0.085f}},
    {"head", {0.0f, 1.22f, 0.7f}, {0.07f, 0.075f}},
};
const LimbNode kQuadrupedSnout[] = {
    {"", {0.0f, 1.23f, 0.84f}, {0.06f, 0.055f}},
    {"", {0.0f, 1.19f, 1.0f}, {0.04f, 0.038f}},
};
const LimbNode kQuadrupedJaw[] = {
    {"jaw", {0.0f, 1.16f, 0.82f}, {0.045f, 0.025f}},
    {"", {0.0f, 1.13f, 0.97f}, {0.033f, 0.018f}},
};
const LimbNode kQuadrupedEar[] = {
    {"ear", {0.06f, 1.31f, 0.74f}, {0.035f, 0.012f}},
    {"", {0.075f, 1.43f, 0.72f}, {0.01f, 0.006f}},
};
const LimbNode kQuadrupedTail[] = {
    {"tail1", {0.0f, 0.92f, -0.65f}, {0.045f, 0.045f}}, {"tail2", {0.0f, 0.9f, -0.8f}, {0.04f, 0.04f}},
    {"tail3", {0.0f, 0.84f, -0.93f}, {0.035f, 0.035f}}, {"tail4", {0.0f, 0.76f, -1.03f}, {0.03f, 0.03f}},
    {"tail5", {0.0f, 0.67f, -1.1f}, {0.025f, 0.025f}},  {"", {0.0f, 0.58f, -1.14f}, {0.016f, 0.016f}},
};
const LimbNode kQuadrupedFrontLeg[] = {
    {"upper_arm", {0.14f, 0.84f, 0.3f}, {0.075f, 0.085f}},
    {"forearm", {0.15f, 0.5f, 0.26f}, {0.045f, 0.05f}},
    {"front_pastern", {0.15f, 0.16f, 0.29f}, {0.032f, 0.035f}},
    {"front_paw", {0.15f, 0.06f, 0.31f}, {0.03f, 0.032f}},
};
const LimbNode kQuadrupedHindLeg[] = {
    {"thigh", {0.13f, 0.82f, -0.5f}, {0.085f, 0.1f}},
    {"hind_shin", {0.15f, 0.52f, -0.38f}, {0.05f, 0.055f}},
    {"hind_pastern", {0.15f, 0.25f, -0.55f}, {0.035f, 0.035f}},
    {"hind_paw", {0.15f, 0.06f, -0.5f}, {0.03f, 0.032f}},
};
// A paw below its joint, toes forwards.
const LimbNode kQuadrupedFrontPaw[] = {
    {"", {0.15f, 0.04f, 0.29f}, {0.045f, 0.035f}},
    {"", {0.15f, 0.035f, 0.38f}, {0.04f, 0.03f}},
};
const LimbNode kQuadrupedHindPaw[] = {
    {"", {0.15f, 0.04f, -0.52f}, {0.045f, 0.035f}},
    {"", {0.15f, 0.035f, -0.43f}, {0.04f, 0.03f}},
};
const LimbShape kQuadrupedTorsoShape{
    .nodes = kQuadrupedTorso, .start_cap = 0.14f, .end_cap = 0.12f, .around = 20, .seam_every = 0, .blend_parent = false};
const LimbShape kQuadrupedNeckShape{
    .nodes = kQuadrupedNeck, .start_cap = 0.05f, .end_cap = 0.05f, .around = 16, .seam_every = 0};
const LimbShape kQuadrupedSnoutShape{.nodes = kQuadrupedSnout, .start_cap = 0.03f, .end_cap = 0.03f};
const LimbShape kQuadrupedJawShape{.nodes = kQuadrupedJaw, .start_cap = 0.02f, .end_cap = 0.02f, .blend_parent = false};
const LimbShape kQuadrupedEarShape{.nodes = kQuadrupedEar, .start_cap = 0.01f, .end_cap = 0.006f, .around = 8};
const LimbShape kQuadrupedTailShape{.nodes = kQuadrupedTail, .start_cap = 0.03f, .end_cap = 0.015f, .around = 12};
const LimbShape kQuadrupedFrontLegShape{.nodes = kQuadrupedFrontLeg, .start_cap = 0.06f, .end_cap = 0.02f};
const LimbShape kQuadrupedHindLegShape{.nodes = kQuadrupedHindLeg, .start_cap = 0.07f, .end_cap = 0.02f};
const LimbShape kQuadrupedFrontPawShape{.nodes = kQuadrupedFrontPaw, .start_cap = 0.03f, .end_cap = 0.03f};
const LimbShape kQuadrupedHindPawShape{.nodes = kQuadrupedHindPaw, .start_cap = 0.03f, .end_cap = 0.03f};

struct QuadrupedRig {
    uint32_t pelvis = 0, chest = 0, neck1 = 0, neck2 = 0, head = 0, jaw = 0;
    std::array<uint32_t, 2> ear{};
    std::vector<uint32_t> tail;
    std::array<std::vector<uint32_t>, 2> front, hind;  // upper, lower, pastern, paw
};

QuadrupedRig buildQuadrupedBody(CharacterBuilder& b)
{
    QuadrupedRig rig;
    uint32_t root = b.addJoint("root", -1, glm::vec3(0.0f));
    auto torso = b.addLimb(root, kQuadrupedTorsoShape, BodySide::Center);
    rig.pelvis = torso[0];
    rig.chest = torso[3];
    auto neck = b.addLimb(rig.chest, kQuadrupedNeckShape, BodySide::Center);
    rig.neck1 = neck[0];
    rig.neck2 = neck[1];
    rig.head = neck[2];
    glm::vec3 muzzle = glm::normalize(glm::vec3(0.0f, -0.25f, 1.0f));
    b.addEllipsoid({0.0f, 1.25f, 0.78f}, {0.095f, 0.1f, 0.13f}, muzzle, kAcross, rig.head, 20);
    b.addLimb(rig.head, kQuadrupedSnoutShape, BodySide::Center);
    rig.jaw = b.addLimb(rig.head, kQuadrupedJawShape, BodySide::Center)[0];
    rig.tail = b.addLimb(rig.pelvis, kQuadrupedTailShape, BodySide::Center);
    for (size_t s = 0; s < 2; ++s) {
        BodySide side = kSides[s];
        rig.ear[s] = b.addLimb(rig.head, kQuadrupedEarShape, side)[0];
        rig.front[s] = b.addLimb(rig.chest, kQuadrupedFrontLegShape, side);
        b.addLimb(rig.front[s][3], kQuadrupedFrontPawShape, side);
        rig.hind[s] = b.addLimb(rig.pelvis, kQuadrupedHindLegShape, side);
        b.addLimb(rig.hind[s][3], kQuadrupedHindPawShape, side);
    }
    return rig;
}

constexpr float kQuadrupedWalkDuration = 0.9f;
constexpr float kQuadrupedStance = 0.55f;
constexpr float kQuadrupedReach = 0.18f;

LegGait quadrupedLeg(const Character& c, const std::vector<uint32_t>& leg, float phase)
{
    float length = glm::distance(bindPosition(c, leg[0]), bindPosition(c, leg[2]));
    return {leg[0], leg[1], leg[2], length, kQuadrupedReach, 0.7f, phase};
}

Animation quadrupedWalk(const Character& c, const QuadrupedRig& rig)
{
    Animation clip = loopingClip("walk", kQuadrupedWalkDuration);
    // Diagonal pairs: left fore with right hind, right fore with left hind.
    std::array<LegGait, 4> legs = {quadrupedLeg(c, rig.front[0], 0.0f), quadrupedLeg(c, rig.hind[1], 0.0f),
                                   quadrupedLeg(c, rig.front[1], 0.5f), quadrupedLeg(c, rig.hind[0], 0.5f)};
    for (const LegGait& leg : legs) addLegGait(clip, leg, kQuadrupedStance);
    glm::vec3 pelvis = c.joints[rig.pelvis].rest.translation;
    addTranslationCurve(clip, rig.pelvis, [&](float phase) {
        return pelvis - glm::vec3(0.0f, hipDrop(legs, kQuadrupedStance, phase), 0.0f);
    });
    addTravellingWave(clip, rig.tail, {.axis = kUp, .amplitude = 0.2f, .lag = 0.12f});
    addSway(clip, rig.neck1, {.axis = kAcross, .amplitude = 0.04f, .cycles = 2});
    return clip;
}

Animation quadrupedIdle(const QuadrupedRig& rig)
{
    Animation clip = loopingClip("idle", 2.0f);
    addBreath(clip, rig.chest, kAcross, 0.02f);
    addTravellingWave(clip, rig.tail, {.axis = kUp, .amplitude = 0.18f, .lag = 0.1f, .cycles = 2});
    addSway(clip, rig.neck2, {.axis = kUp, .amplitude = 0.2f});
    addSway(clip, rig.head, {.axis = kAcross, .amplitude = 0.08f, .delay = 0.3f});
    addSway(clip, rig.jaw, {.axis = kAcross, .amplitude = 0.05f, .offset = 0.08f, .cycles = 4});  // panting
    // Ears twitch now and then: held keys.
    const std::array<float, 3> phases = {0.0f, 0.4f, 0.5f};
    const std::array<float, 3> flick = {0.0f, -0.4f, 0.0f};
    for (size_t s = 0; s < 2; ++s) addHeldTurns(clip, rig.ear[s], s == 0 ? kForward : -kForward, phases, flick);
    return clip;
}

Character makeQuadruped()
{
    CharacterBuilder b;
    QuadrupedRig rig = buildQuadrupedBody(b);
    Character c = b.finish("quadruped", packColor(0.55f, 0.42f, 0.3f));
    c.animations = {quadrupedWalk(c, rig), quadrupedIdle(rig)};
    c.walk_speed = gaitSpeed(2.0f * kQuadrupedReach, kQuadrupedStance, kQuadrupedWalkDuration);
    return c;
}

// In the order of kNames.
constexpr std::array<Character (*)(), 5> kMakers = {makeBiped, makeQuadruped, makeSpider, makeWinged, makeSerpent};

}  // namespace

std::span<const std::string_view> proceduralCharacterNames() { return kNames; }

Character makeProceduralCharacter(std::string_view name)
{
    for (size_t i = 0; i < kNames.size(); ++i)
        if (kNames[i] == name) return kMakers[i]();
    failInput("unknown built-in character '{}' (known: {})", name, fmt::join(kNames, ", "));
}

}  // namespace tessera
