#include "crowd/procedural_creatures.h"

#include <array>
#include <cmath>
#include <numbers>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "crowd/procedural_body.h"
#include "crowd/procedural_motion.h"

namespace tessera {
namespace {

constexpr std::array<BodySide, 2> kSides = {BodySide::Left, BodySide::Right};
constexpr float kDegrees = std::numbers::pi_v<float> / 180.0f;
constexpr float kTwoPi = 2.0f * std::numbers::pi_v<float>;

// A spider about 1 m across: cephalothorax and abdomen, fangs, pedipalps, eight legs.
const LimbNode kSpiderFang[] = {
    {"chelicera", {0.03f, 0.24f, 0.17f}, {0.025f, 0.025f}},
    {"", {0.03f, 0.17f, 0.21f}, {0.012f, 0.012f}},
};
const LimbNode kSpiderPalp[] = {
    {"palp", {0.06f, 0.23f, 0.16f}, {0.018f, 0.018f}},
    {"palp_tip", {0.09f, 0.27f, 0.26f}, {0.015f, 0.015f}},
    {"", {0.1f, 0.19f, 0.32f}, {0.012f, 0.012f}},
};

// The left legs from front to back: the angle from +X towards +Z the leg points at, its size.
struct SpiderLeg {
    float angle = 0.0f;  // degrees
    float scale = 1.0f;
    std::array<std::string_view, 3> joints;
};
const SpiderLeg kSpiderLegs[] = {
    {50.0f, 1.1f, {"femur1", "tibia1", "tarsus1"}},
    {20.0f, 1.0f, {"femur2", "tibia2", "tarsus2"}},
    {-15.0f, 0.95f, {"femur3", "tibia3", "tarsus3"}},
    {-45.0f, 1.05f, {"femur4", "tibia4", "tarsus4"}},
};
const glm::vec3 kSpiderThorax{0.0f, 0.25f, 0.06f};
const LimbShape kSpiderFangShape{.nodes = kSpiderFang, .start_cap = 0.015f, .end_cap = 0.01f, .around = 8};
const LimbShape kSpiderPalpShape{.nodes = kSpiderPalp, .start_cap = 0.01f, .end_cap = 0.01f, .around = 8};

// A leg rising from the thorax's side to its knee, then down to the ground in two segments.
std::array<LimbNode, 4> spiderLegNodes(const SpiderLeg& leg, glm::vec3 out)
{
    glm::vec3 base = kSpiderThorax + glm::vec3(0.08f * out.x, -0.01f, 0.1f * out.z);
    glm::vec3 knee = base + leg.scale * (0.17f * out + glm::vec3(0.0f, 0.16f, 0.0f));
    glm::vec3 ankle = knee + leg.scale * (0.15f * out - glm::vec3(0.0f, 0.12f, 0.0f));
    glm::vec3 tip = ankle + 0.09f * leg.scale * out - glm::vec3(0.0f, ankle.y, 0.0f);
    return {{{leg.joints[0], base, glm::vec2(0.026f)},
             {leg.joints[1], knee, glm::vec2(0.02f)},
             {leg.joints[2], ankle, glm::vec2(0.014f)},
             {"", tip, glm::vec2(0.007f)}}};
}

struct SpiderRig {
    uint32_t thorax = 0, abdomen = 0;
    std::array<uint32_t, 2> palp{};
    std::vector<SweepGait> legs;  // every leg's joints and geometry, left then right; phases of the walk
};

constexpr float kSpiderWalkDuration = 0.8f;
constexpr float kSpiderStance = 0.5f;
constexpr float kSpiderStep = 0.14f;

SpiderRig buildSpiderBody(CharacterBuilder& b)
{
    SpiderRig rig;
    uint32_t root = b.addJoint("root", -1, glm::vec3(0.0f));
    rig.thorax = b.addJoint("thorax", int32_t(root), kSpiderThorax);
    b.addEllipsoid(kSpiderThorax, {0.11f, 0.075f, 0.13f}, kForward, kAcross, rig.thorax, 20);
    rig.abdomen = b.addJoint("abdomen", int32_t(rig.thorax), {0.0f, 0.27f, -0.08f});
    glm::vec3 abdomen_axis = glm::normalize(glm::vec3(0.0f, 0.15f, -1.0f));  // tilted up behind
    b.addEllipsoid({0.0f, 0.31f, -0.27f}, {0.16f, 0.14f, 0.2f}, abdomen_axis, kAcross, rig.abdomen, 24);
    for (size_t s = 0; s < 2; ++s) {
        BodySide side = kSides[s];
        b.addLimb(rig.thorax, kSpiderFangShape, side);
        rig.palp[s] = b.addLimb(rig.thorax, kSpiderPalpShape, side)[0];
        for (size_t i = 0; i < std::size(kSpiderLegs); ++i) {
            const SpiderLeg& leg = kSpiderLegs[i];
            glm::vec3 out(std::cos(leg.angle * kDegrees), 0.0f, std::sin(leg.angle * kDegrees));
            std::array<LimbNode, 4> nodes = spiderLegNodes(leg, out);
            glm::vec3 across(-out.z, 0.0f, out.x);  // horizontal, square to the leg's vertical plane
            LimbShape shape{.nodes = nodes, .side = across, .start_cap = 0.02f, .end_cap = 0.008f, .ring_spacing = 0.035f};
            auto joints = b.addLimb(rig.thorax, shape, side);
            glm::vec3 reach = nodes[3].position - nodes[0].position;
            // Alternating tetrapods: left 1 and 3 with right 2 and 4.
            rig.legs.push_back({.base = joints[0],
                                .fold = joints[1],
                                .direction = glm::vec2(out.x, out.z),
                                .radius = glm::length(glm::vec2(reach.x, reach.z)),
                                .step = kSpiderStep,
                                .lift = 0.35f,
                                .fold_angle = -0.25f,
                                .phase = (i + s) % 2 == 0 ? 0.0f : 0.5f,
                                .right = side == BodySide::Right});
        }
    }
    return rig;
}

Animation spiderWalk(const Character& c, const SpiderRig& rig)
{
    Animation clip = loopingClip("walk", kSpiderWalkDuration);
    for (const SweepGait& leg : rig.legs) addSweepGait(clip, leg, kSpiderStance);
    glm::vec3 thorax = c.joints[rig.thorax].rest.translation;
    addTranslationCurve(clip, rig.thorax, [&](float phase) {  // a bob with every step
        return thorax + glm::vec3(0.0f, 0.008f * std::sin(2.0f * kTwoPi * phase), 0.0f);
    });
    addSway(clip, rig.abdomen, {.axis = kUp, .amplitude = 0.06f});
    for (size_t s = 0; s < 2; ++s)
        addSway(clip, rig.palp[s], {.axis = kAcross, .amplitude = 0.15f, .delay = 0.5f * float(s)});
    return clip;
}

Animation spiderIdle(const SpiderRig& rig)
{
    Animation clip = loopingClip("idle", 1.6f);
    addBreath(clip, rig.abdomen, kAcross, -0.06f);
    // The palps twitch, as spiders' do: held keys.
    const std::array<float, 5> phases = {0.0f, 0.2f, 0.35f, 0.6f, 0.75f};
    const std::array<float, 5> twitch = {0.0f, -0.3f, 0.0f, -0.2f, 0.0f};
    for (uint32_t palp : rig.palp) addHeldTurns(clip, palp, kAcross, phases, twitch);
    for (size_t i = 0; i < rig.legs.size(); ++i)
        addSway(clip, rig.legs[i].base, {.axis = kUp, .amplitude = 0.03f, .delay = 0.125f * float(i % 4)});
    return clip;
}

}  // namespace

Character makeSpider()
{
    CharacterBuilder b;
    SpiderRig rig = buildSpiderBody(b);
    Character c = b.finish("spider", packColor(0.42f, 0.24f, 0.5f));
    c.animations = {spiderWalk(c, rig), spiderIdle(rig)};
    c.walk_speed = gaitSpeed(kSpiderStep, kSpiderStance, kSpiderWalkDuration);
    return c;
}

namespace {

// A bird-like creature: body, long neck and beak, wings of 3 m span, two legs, a long tail.
const LimbNode kWingedTorso[] = {
    {"pelvis", {0.0f, 0.76f, -0.22f}, {0.14f, 0.15f}},
    {"spine1", {0.0f, 0.8f, 0.0f}, {0.16f, 0.18f}},
    {"chest", {0.0f, 0.85f, 0.2f}, {0.15f, 0.17f}},
    {"", {0.0f, 0.92f, 0.36f}, {0.09f, 0.1f}},
};
const LimbNode kWingedNeck[] = {
    {"neck1", {0.0f, 0.92f, 0.3f}, glm::vec2(0.075f)},
    {"neck2", {0.0f, 1.04f, 0.4f}, glm::vec2(0.065f)},
    {"neck3", {0.0f, 1.16f, 0.46f}, glm::vec2(0.055f)},
    {"head", {0.0f, 1.26f, 0.5f}, glm::vec2(0.05f)},
};
const LimbNode kWingedBeak[] = {
    {"beak", {0.0f, 1.29f, 0.62f}, {0.03f, 0.035f}},
    {"", {0.0f, 1.26f, 0.78f}, {0.006f, 0.008f}},
};
const LimbNode kWingedTail[] = {
    {"tail1", {0.0f, 0.76f, -0.36f}, glm::vec2(0.07f)},  {"tail2", {0.0f, 0.74f, -0.52f}, glm::vec2(0.055f)},
    {"tail3", {0.0f, 0.72f, -0.68f}, glm::vec2(0.042f)}, {"tail4", {0.0f, 0.7f, -0.84f}, glm::vec2(0.032f)},
    {"tail5", {0.0f, 0.68f, -0.98f}, glm::vec2(0.024f)}, {"tail6", {0.0f, 0.66f, -1.1f}, glm::vec2(0.018f)},
    {"", {0.0f, 0.65f, -1.2f}, glm::vec2(0.012f)},
};
// The wing's bones run along its leading edge; its chord (radius.x, along Z) trails behind them.
const LimbNode kWingedWing[] = {
    {"wing_upper", {0.12f, 0.95f, 0.18f}, {0.16f, 0.045f}, {0.0f, 0.0f, -0.1f}},
    {"wing_fore", {0.55f, 1.02f, 0.12f}, {0.24f, 0.04f}, {0.0f, 0.0f, -0.16f}},
    {"wing_hand", {0.98f, 1.06f, 0.06f}, {0.22f, 0.03f}, {0.0f, 0.0f, -0.14f}},
    {"wing_tip", {1.3f, 1.08f, 0.0f}, {0.15f, 0.02f}, {0.0f, 0.0f, -0.1f}},
    {"", {1.55f, 1.09f, -0.06f}, {0.04f, 0.01f}, {0.0f, 0.0f, -0.03f}},
};
const LimbNode kWingedLeg[] = {
    {"thigh", {0.11f, 0.72f, -0.05f}, {0.07f, 0.075f}},
    {"shin", {0.13f, 0.45f, 0.06f}, glm::vec2(0.045f)},
    {"tarsus", {0.13f, 0.2f, -0.04f}, glm::vec2(0.03f)},
    {"foot", {0.13f, 0.05f, 0.0f}, glm::vec2(0.025f)},
};
const LimbNode kWingedFoot[] = {
    {"", {0.13f, 0.035f, -0.05f}, {0.035f, 0.03f}},
    {"toe", {0.13f, 0.03f, 0.06f}, {0.04f, 0.025f}},
    {"", {0.13f, 0.025f, 0.16f}, {0.03f, 0.018f}},
};
const LimbShape kWingedTorsoShape{
    .nodes = kWingedTorso, .start_cap = 0.12f, .end_cap = 0.06f, .around = 20, .seam_every = 0, .blend_parent = false};
const LimbShape kWingedNeckShape{.nodes = kWingedNeck, .start_cap = 0.04f, .end_cap = 0.04f, .seam_every = 0};
const LimbShape kWingedBeakShape{.nodes = kWingedBeak, .start_cap = 0.02f, .end_cap = 0.006f, .blend_parent = false};
const LimbShape kWingedTailShape{.nodes = kWingedTail, .start_cap = 0.04f, .end_cap = 0.012f, .seam_every = 2};
const LimbShape kWingedWingShape{
    .nodes = kWingedWing, .side = kForward, .start_cap = 0.05f, .end_cap = 0.05f, .around = 16};
const LimbShape kWingedLegShape{.nodes = kWingedLeg, .start_cap = 0.05f, .end_cap = 0.02f};
const LimbShape kWingedFootShape{.nodes = kWingedFoot, .start_cap = 0.03f, .end_cap = 0.02f};

struct WingedRig {
    uint32_t pelvis = 0, chest = 0, neck1 = 0, neck3 = 0, head = 0;
    std::vector<uint32_t> tail;
    std::array<std::vector<uint32_t>, 2> wing, leg;  // upper, fore, hand, tip; thigh, shin, tarsus, foot
};

WingedRig buildWingedBody(CharacterBuilder& b)
{
    WingedRig rig;
    uint32_t root = b.addJoint("root", -1, glm::vec3(0.0f));
    auto torso = b.addLimb(root, kWingedTorsoShape, BodySide::Center);
    rig.pelvis = torso[0];
    rig.chest = torso[2];
    auto neck = b.addLimb(rig.chest, kWingedNeckShape, BodySide::Center);
    rig.neck1 = neck[0];
    rig.neck3 = neck[2];
    rig.head = neck[3];
    b.addEllipsoid({0.0f, 1.3f, 0.55f}, {0.065f, 0.07f, 0.1f}, kForward, kAcross, rig.head, 16);
    b.addLimb(rig.head, kWingedBeakShape, BodySide::Center);
    rig.tail = b.addLimb(rig.pelvis, kWingedTailShape, BodySide::Center);
    b.addEllipsoid({0.0f, 0.655f, -1.2f}, {0.08f, 0.012f, 0.1f}, kForward, kAcross, rig.tail.back(), 12);  // the tail's fan
    for (size_t s = 0; s < 2; ++s) {
        BodySide side = kSides[s];
        rig.wing[s] = b.addLimb(rig.chest, kWingedWingShape, side);
        rig.leg[s] = b.addLimb(rig.pelvis, kWingedLegShape, side);
        b.addLimb(rig.leg[s][3], kWingedFootShape, side);
    }
    return rig;
}

constexpr float kWingedWalkDuration = 1.0f;
constexpr float kWingedStance = 0.6f;
constexpr float kWingedReach = 0.16f;

Animation wingedWalk(const Character& c, const WingedRig& rig)
{
    Animation clip = loopingClip("walk", kWingedWalkDuration);
    std::array<LegGait, 2> legs;
    for (size_t s = 0; s < 2; ++s) {
        const std::vector<uint32_t>& leg = rig.leg[s];
        float length = glm::distance(bindPosition(c, leg[0]), bindPosition(c, leg[2]));
        legs[s] = {leg[0], leg[1], leg[2], length, kWingedReach, 0.8f, 0.5f * float(s)};
        addLegGait(clip, legs[s], kWingedStance);
        // The wings rise and fall a little and fold back as they rise.
        Sway flap{.axis = kForward, .amplitude = 0.12f};
        Sway fold{.axis = kUp, .amplitude = 0.08f, .delay = 0.1f};
        addSway(clip, rig.wing[s][0], s == 0 ? flap : mirrored(flap));
        addSway(clip, rig.wing[s][2], s == 0 ? fold : mirrored(fold));
    }
    glm::vec3 pelvis = c.joints[rig.pelvis].rest.translation;
    addTranslationCurve(clip, rig.pelvis, [&](float phase) {
        return pelvis - glm::vec3(0.0f, hipDrop(legs, kWingedStance, phase), 0.0f);
    });
    // A bird's head bob: the neck pumps twice a cycle, the head keeps level.
    addSway(clip, rig.neck1, {.axis = kAcross, .amplitude = 0.08f, .cycles = 2});
    addSway(clip, rig.head, {.axis = kAcross, .amplitude = -0.08f, .cycles = 2});
    addTravellingWave(clip, rig.tail, {.axis = kUp, .amplitude = 0.06f, .lag = 0.1f});
    return clip;
}

Animation wingedIdle(const WingedRig& rig)
{
    Animation clip = loopingClip("idle", 2.0f);
    addBreath(clip, rig.chest, kAcross, -0.03f);
    Sway flap{.axis = kForward, .amplitude = 0.05f, .delay = 0.1f};
    Sway fold{.axis = kUp, .amplitude = 0.05f, .delay = 0.3f};
    for (size_t s = 0; s < 2; ++s) {
        addSway(clip, rig.wing[s][0], s == 0 ? flap : mirrored(flap));
        addSway(clip, rig.wing[s][2], s == 0 ? fold : mirrored(fold));
    }
    addSway(clip, rig.neck3, {.axis = kUp, .amplitude = 0.3f});
    addTravellingWave(clip, rig.tail, {.axis = kUp, .amplitude = 0.06f, .lag = 0.08f});
    return clip;
}

}  // namespace

Character makeWinged()
{
    CharacterBuilder b;
    WingedRig rig = buildWingedBody(b);
    Character c = b.finish("winged", packColor(0.25f, 0.55f, 0.7f));
    c.animations = {wingedWalk(c, rig), wingedIdle(rig)};
    c.walk_speed = gaitSpeed(2.0f * kWingedReach, kWingedStance, kWingedWalkDuration);
    return c;
}

namespace {

// A snake 3.4 m long lying on the ground, its body a chain of segments from the neck back.
constexpr uint32_t kSerpentSegments = 28;
constexpr float kSerpentNeck = 1.55f;           // z of the first body joint
constexpr float kSerpentSegmentLength = 0.115f;
constexpr uint32_t kSerpentWaveSegments = 14;   // body segments per wavelength: two waves along the body
constexpr float kSerpentWalkDuration = 1.6f;

// The body's radius at fraction t of its length from the neck: thickest over the middle.
float serpentRadius(float t)
{
    if (t < 0.25f) return 0.06f + (0.1f - 0.06f) * t / 0.25f;
    if (t < 0.6f) return 0.1f;
    return 0.1f + (0.012f - 0.1f) * (t - 0.6f) / 0.4f;
}

const LimbNode kSerpentTongue[] = {
    {"tongue", {0.0f, 0.045f, 1.78f}, {0.007f, 0.004f}},
    {"", {0.0f, 0.045f, 1.88f}, {0.004f, 0.003f}},
};
const LimbShape kSerpentTongueShape{
    .nodes = kSerpentTongue, .start_cap = 0.005f, .end_cap = 0.004f, .around = 8, .blend_parent = false};

// The body from the neck to the tail's tip, a joint at every segment but the tip (named after
// `names`), its sections flattened as it lies on its belly.
std::vector<LimbNode> serpentBodyNodes(const std::vector<std::string>& names)
{
    std::vector<LimbNode> nodes;
    for (uint32_t k = 0; k <= kSerpentSegments; ++k) {
        float r = serpentRadius(float(k) / float(kSerpentSegments));
        glm::vec2 section(1.15f * r, 0.85f * r);
        glm::vec3 center(0.0f, section.y, kSerpentNeck - float(k) * kSerpentSegmentLength);
        nodes.push_back({k < kSerpentSegments ? std::string_view(names[k]) : std::string_view(), center, section});
    }
    return nodes;
}

struct SerpentRig {
    uint32_t root = 0, head = 0, jaw = 0, tongue = 0;
    std::vector<uint32_t> body;  // neck to tail
};

SerpentRig buildSerpentBody(CharacterBuilder& b)
{
    SerpentRig rig;
    rig.root = b.addJoint("root", -1, glm::vec3(0.0f));
    std::vector<std::string> names;
    for (uint32_t k = 0; k < kSerpentSegments; ++k) names.push_back(fmt::format("body{:02}", k));
    std::vector<LimbNode> nodes = serpentBodyNodes(names);
    rig.body = b.addLimb(rig.root,
                         {.nodes = nodes, .start_cap = 0.06f, .end_cap = 0.03f, .around = 20, .ring_spacing = 0.035f,
                          .seam_every = 4, .blend_parent = false},
                         BodySide::Center);
    rig.head = b.addJoint("head", int32_t(rig.body[0]), {0.0f, 0.06f, 1.6f});
    b.addEllipsoid({0.0f, 0.07f, 1.68f}, {0.095f, 0.055f, 0.14f}, kForward, kAcross, rig.head, 20);
    for (BodySide side : kSides)  // eyes
        b.addEllipsoid(onSide({0.06f, 0.1f, 1.72f}, side), glm::vec3(0.02f), kForward, kAcross, rig.head, 8);
    rig.jaw = b.addJoint("jaw", int32_t(rig.head), {0.0f, 0.04f, 1.6f});
    b.addEllipsoid({0.0f, 0.035f, 1.68f}, {0.08f, 0.028f, 0.12f}, kForward, kAcross, rig.jaw, 16);
    rig.tongue = b.addLimb(rig.jaw, kSerpentTongueShape, BodySide::Center)[0];
    return rig;
}

// Lateral undulation: a wave running from the neck to the tail, the body kept about its place.
void addUndulation(Animation& clip, const Character& c, const SerpentRig& rig, const TravellingWave& wave)
{
    addTravellingWave(clip, rig.body, wave);
    addWaveCentring(clip, c, rig.root, rig.body, wave);
}

Animation serpentWalk(const Character& c, const SerpentRig& rig)
{
    Animation clip = loopingClip("walk", kSerpentWalkDuration);
    TravellingWave wave{.axis = kUp, .amplitude = 0.5f, .lag = 1.0f / float(kSerpentWaveSegments)};
    addUndulation(clip, c, rig, wave);
    addRotationCurve(clip, rig.head, [&](float phase) { return turn(kUp, -0.6f * wave.heading(0, phase)); });
    return clip;
}

Animation serpentIdle(const Character& c, const SerpentRig& rig)
{
    Animation clip = loopingClip("idle", 2.0f);
    addUndulation(clip, c, rig, {.axis = kUp, .amplitude = 0.06f, .lag = 0.05f});
    addSway(clip, rig.head, {.axis = kAcross, .amplitude = 0.05f, .offset = -0.12f});
    addBreath(clip, rig.jaw, kAcross, 0.06f);
    // The tongue flicks out twice and is drawn in between: held keys.
    const std::array<float, 5> phases = {0.0f, 0.3f, 0.36f, 0.42f, 0.48f};
    const std::array<float, 5> scales = {0.1f, 1.0f, 0.1f, 1.0f, 0.1f};
    addHeldScales(clip, rig.tongue, phases, scales);
    return clip;
}

}  // namespace

Character makeSerpent()
{
    CharacterBuilder b;
    SerpentRig rig = buildSerpentBody(b);
    Character c = b.finish("serpent", packColor(0.35f, 0.62f, 0.25f));
    c.animations = {serpentWalk(c, rig), serpentIdle(c, rig)};
    // Without slipping, a snake moves one wavelength of its body per wave.
    c.walk_speed = float(kSerpentWaveSegments) * kSerpentSegmentLength / kSerpentWalkDuration;
    return c;
}

}  // namespace tessera
