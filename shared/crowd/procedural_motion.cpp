#include "crowd/procedural_motion.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <numbers>
#include <vector>

namespace tessera {
namespace {

constexpr float kTwoPi = 2.0f * std::numbers::pi_v<float>;

glm::vec4 rotationValue(glm::quat q)
{
    q = glm::normalize(q);
    if (q.w < 0.0f) q = -q;
    return {q.x, q.y, q.z, q.w};
}

// Key times 0, duration / keys, ..., duration; the last exactly the clip's duration.
std::vector<float> loopTimes(float duration, uint32_t keys)
{
    std::vector<float> times(keys + 1);
    for (uint32_t i = 0; i < keys; ++i) times[i] = duration * float(i) / float(keys);
    times[keys] = duration;
    return times;
}

// Samples `value` at each key's phase; the closing key evaluates phase 0 again, so it has the
// first key's bits.
AnimationChannel sampledChannel(uint32_t joint, ChannelPath path, float duration, uint32_t keys,
                                const std::function<glm::vec4(float)>& value)
{
    AnimationChannel channel;
    channel.joint = joint;
    channel.path = path;
    channel.interpolation = Interpolation::Linear;
    channel.times = loopTimes(duration, keys);
    for (uint32_t i = 0; i <= keys; ++i) channel.values.push_back(value(float(i % keys) / float(keys)));
    return channel;
}

float wrap(float phase) { return phase - std::floor(phase); }

float smoothStep(float x) { return x * x * (3.0f - 2.0f * x); }

}  // namespace

glm::vec3 bindPosition(const Character& character, uint32_t joint)
{
    return glm::vec3(glm::inverse(character.joints[joint].inverse_bind)[3]);
}

Animation loopingClip(std::string name, float duration)
{
    Animation clip;
    clip.name = std::move(name);
    clip.duration = duration;
    return clip;
}

glm::quat turn(glm::vec3 axis, float angle) { return glm::angleAxis(angle, axis); }

void addRotationCurve(Animation& clip, uint32_t joint, const std::function<glm::quat(float)>& curve, uint32_t keys)
{
    clip.channels.push_back(sampledChannel(joint, ChannelPath::Rotation, clip.duration, keys,
                                           [&](float phase) { return rotationValue(curve(phase)); }));
}

void addTranslationCurve(Animation& clip, uint32_t joint, const std::function<glm::vec3(float)>& curve, uint32_t keys)
{
    clip.channels.push_back(sampledChannel(joint, ChannelPath::Translation, clip.duration, keys,
                                           [&](float phase) { return glm::vec4(curve(phase), 0.0f); }));
}

float Sway::angle(float phase) const
{
    return offset + amplitude * std::sin(kTwoPi * (float(cycles) * phase - delay));
}

void addSway(Animation& clip, uint32_t joint, const Sway& sway)
{
    addRotationCurve(clip, joint, [&](float phase) { return turn(sway.axis, sway.angle(phase)); });
}

Sway mirrored(Sway sway)
{
    sway.axis = {sway.axis.x, -sway.axis.y, -sway.axis.z};
    return sway;
}

void addBreath(Animation& clip, uint32_t joint, glm::vec3 axis, float angle)
{
    AnimationChannel channel;
    channel.joint = joint;
    channel.path = ChannelPath::Rotation;
    channel.interpolation = Interpolation::CubicSpline;
    channel.times = loopTimes(clip.duration, 2);
    const glm::vec4 flat(0.0f);
    const glm::vec4 rest = rotationValue(glm::quat(1.0f, 0.0f, 0.0f, 0.0f));
    const glm::vec4 held = rotationValue(turn(axis, angle));
    channel.values = {flat, rest, flat, flat, held, flat, flat, rest, flat};
    clip.channels.push_back(std::move(channel));
}

namespace {

AnimationChannel heldChannel(const Animation& clip, uint32_t joint, ChannelPath path, std::span<const float> phases,
                             const std::function<glm::vec4(size_t)>& value)
{
    assert(!phases.empty() && phases.front() == 0.0f && phases.back() < 1.0f);
    AnimationChannel channel;
    channel.joint = joint;
    channel.path = path;
    channel.interpolation = Interpolation::Step;
    for (size_t i = 0; i < phases.size(); ++i) {
        channel.times.push_back(phases[i] * clip.duration);
        channel.values.push_back(value(i));
    }
    channel.times.push_back(clip.duration);
    channel.values.push_back(value(0));
    return channel;
}

}  // namespace

void addHeldTurns(Animation& clip, uint32_t joint, glm::vec3 axis, std::span<const float> phases,
                  std::span<const float> angles)
{
    assert(phases.size() == angles.size() && angles.back() == angles.front());
    clip.channels.push_back(heldChannel(clip, joint, ChannelPath::Rotation, phases,
                                        [&](size_t i) { return rotationValue(turn(axis, angles[i])); }));
}

void addHeldScales(Animation& clip, uint32_t joint, std::span<const float> phases, std::span<const float> scales)
{
    assert(phases.size() == scales.size() && scales.back() == scales.front());
    clip.channels.push_back(heldChannel(clip, joint, ChannelPath::Scale, phases,
                                        [&](size_t i) { return glm::vec4(glm::vec3(scales[i]), 0.0f); }));
}

FootPhase footPhase(float phase, float stance)
{
    float p = wrap(phase);
    if (p < stance) return {1.0f - 2.0f * p / stance, 0.0f};
    float s = (p - stance) / (1.0f - stance);
    return {-1.0f + 2.0f * smoothStep(s), std::sin(0.5f * kTwoPi * s)};
}

namespace {

// The hip angle (radians, positive: the foot forwards) that puts the ankle `reach` (-1..1) of
// the way to its furthest: an arcsine, so that a planted foot moves at constant speed.
float hipAngle(const LegGait& leg, float reach) { return std::asin(reach * leg.reach / leg.length); }

}  // namespace

void addLegGait(Animation& clip, const LegGait& leg, float stance)
{
    auto foot = [&](float phase) { return footPhase(phase + leg.phase, stance); };
    // Facing +Z, a positive turn about X swings what hangs below a joint backwards.
    addRotationCurve(clip, leg.hip, [&](float phase) { return turn(kAcross, -hipAngle(leg, foot(phase).reach)); });
    addRotationCurve(clip, leg.knee, [&](float phase) { return turn(kAcross, leg.knee_bend * foot(phase).lift); });
    addRotationCurve(clip, leg.ankle, [&](float phase) {
        FootPhase f = foot(phase);
        return turn(kAcross, hipAngle(leg, f.reach) - leg.knee_bend * f.lift);
    });
}

float hipDrop(std::span<const LegGait> legs, float stance, float phase)
{
    float drop = 0.0f;
    bool planted = false;
    for (const LegGait& leg : legs) {
        FootPhase f = footPhase(phase + leg.phase, stance);
        if (f.lift > 0.0f) continue;
        float d = leg.length * (1.0f - std::cos(hipAngle(leg, f.reach)));
        drop = planted ? std::min(drop, d) : d;
        planted = true;
    }
    return drop;
}

void addSweepGait(Animation& clip, const SweepGait& leg, float stance)
{
    float mirror = leg.right ? -1.0f : 1.0f;
    glm::vec3 out(mirror * leg.direction.x, 0.0f, leg.direction.y);
    glm::vec3 lift_axis = glm::cross(out, kUp);  // a positive turn about it raises the tip
    float rest_angle = std::atan2(leg.direction.y, leg.direction.x);  // from +X towards +Z, left side
    auto foot = [&](float phase) { return footPhase(phase + leg.phase, stance); };
    addRotationCurve(clip, leg.base, [&](float phase) {
        FootPhase f = foot(phase);
        // The yaw that moves the tip reach * step / 2 along Z: turning about +Y by a takes the
        // angle from +X towards +Z from b to b - a; mirrored on the right.
        float v = std::clamp(std::sin(rest_angle) + f.reach * leg.step / (2.0f * leg.radius), -1.0f, 1.0f);
        float yaw = mirror * (rest_angle - std::asin(v));
        return turn(kUp, yaw) * turn(lift_axis, leg.lift * f.lift);
    });
    addRotationCurve(clip, leg.fold, [&](float phase) { return turn(lift_axis, leg.fold_angle * foot(phase).lift); });
}

float TravellingWave::heading(size_t link, float phase) const
{
    return amplitude * std::sin(kTwoPi * (float(cycles) * phase - float(link) * lag));
}

void addTravellingWave(Animation& clip, std::span<const uint32_t> chain, const TravellingWave& wave)
{
    for (size_t k = 0; k < chain.size(); ++k)
        addRotationCurve(clip, chain[k], [&](float phase) {
            float parent = k == 0 ? 0.0f : wave.heading(k - 1, phase);
            return turn(wave.axis, wave.heading(k, phase) - parent);
        });
}

void addWaveCentring(Animation& clip, const Character& character, uint32_t root, std::span<const uint32_t> chain,
                     const TravellingWave& wave)
{
    std::vector<glm::vec3> rest(chain.size());
    glm::vec3 rest_centroid(0.0f);
    for (size_t k = 0; k < chain.size(); ++k) {
        rest[k] = bindPosition(character, chain[k]) - bindPosition(character, root);
        rest_centroid += rest[k] / float(chain.size());
    }
    glm::vec3 rest_translation = character.joints[root].rest.translation;
    addTranslationCurve(clip, root, [&](float phase) {
        glm::vec3 joint = rest[0];
        glm::vec3 centroid = joint / float(chain.size());
        for (size_t k = 1; k < chain.size(); ++k) {
            joint += turn(wave.axis, wave.heading(k - 1, phase)) * (rest[k] - rest[k - 1]);
            centroid += joint / float(chain.size());
        }
        return rest_translation + rest_centroid - centroid;
    });
}

}  // namespace tessera
