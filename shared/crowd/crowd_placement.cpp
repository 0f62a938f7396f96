#include "crowd/crowd_placement.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <numbers>

#include <glm/gtc/matrix_transform.hpp>

#include "util/split_mix.h"

namespace tessera {
namespace {


constexpr float kWalkers = 0.75f;  // the share of instances that walk (where their character can)

// Mesh units to world units: characters in metres keep their size; others (files in
// centimetres, in inches) are brought to a person's height. A serpent is long, not tall.
float unitScale(const CrowdCharacter& c)
{
    return c.extent >= 0.2f && c.extent <= 10.0f ? 1.0f : 1.8f / std::max(c.height, 1e-6f);
}

uint32_t tinted(uint32_t color, float factor)
{
    uint32_t out = color & 0xff000000u;
    for (int shift = 0; shift < 24; shift += 8) {
        float v = float((color >> shift) & 0xffu) * factor;
        out |= uint32_t(std::clamp(v + 0.5f, 0.0f, 255.0f)) << shift;
    }
    return out;
}

}  // namespace

Crowd::Crowd(const CrowdSpec& spec, const CrowdAssetsView& assets) : spec_(spec), assets_(assets)
{
    assert(!assets.characters.empty());
    plans_.resize(spec.count);
    const glm::vec2 extent = glm::max(spec.area_max - spec.area_min, glm::vec2(0.0f));
    for (uint32_t i = 0; i < spec.count; ++i) {
        SplitMix64 random{spec.seed * 0x2545f4914f6cdd1dull + i};
        InstancePlan& p = plans_[i];
        p.character = i % uint32_t(assets.characters.size());
        const CrowdCharacter& c = assets.characters[p.character];
        p.scale = unitScale(c) * random.uniform(0.9f, 1.1f);
        p.walking = c.walk != kNoAnimation && c.walk_speed > 0.0f && random.uniform(0.0f, 1.0f) < kWalkers;
        uint32_t clip = p.walking ? c.walk : (c.idle != kNoAnimation ? c.idle : 0);
        p.clip = c.first_animation + clip;
        p.rate = random.uniform(0.85f, 1.15f);
        p.phase = random.uniform(0.0f, std::max(assets.animations[p.clip].duration, 0.0f));
        p.color = tinted(c.color, random.uniform(0.8f, 1.15f));
        float largest = 0.5f * std::min(extent.x, extent.y);
        p.radius = p.walking ? std::min(random.uniform(3.0f, 25.0f), largest) : 0.0f;
        glm::vec2 lo = spec.area_min + p.radius, hi = spec.area_max - p.radius;
        p.centre = glm::vec2(random.uniform(lo.x, std::max(lo.x, hi.x)), random.uniform(lo.y, std::max(lo.y, hi.y)));
        p.angle = random.uniform(0.0f, 2.0f * std::numbers::pi_v<float>);
        if (p.walking && p.radius > 0.0f) {
            float speed = c.walk_speed * p.scale * p.rate;  // world units per second
            p.angular_speed = speed / p.radius * (random.next() & 1 ? 1.0f : -1.0f);
        }
    }
}

double Crowd::clipTime(uint32_t instance, uint64_t frame) const
{
    const InstancePlan& p = plans_[instance];
    return double(p.phase) + double(p.rate) * double(frame) * kCrowdFrameSeconds;
}

glm::mat4 Crowd::transformAt(uint32_t instance, uint64_t frame) const
{
    const InstancePlan& p = plans_[instance];
    const CrowdCharacter& c = assets_.characters[p.character];
    // The angle in double: frame counts of a long loop would otherwise lose its fraction.
    double angle = double(p.angle) + double(p.angular_speed) * double(frame) * kCrowdFrameSeconds;
    glm::vec2 at = p.centre;
    float yaw = p.angle;
    if (p.walking && p.radius > 0.0f) {
        float cos_a = float(std::cos(angle)), sin_a = float(std::sin(angle));
        at += p.radius * glm::vec2(cos_a, sin_a);
        glm::vec2 heading = (p.angular_speed >= 0.0f ? 1.0f : -1.0f) * glm::vec2(-sin_a, cos_a);
        yaw = std::atan2(heading.x, heading.y);  // +Z, the character's front, turned onto the heading
    }
    glm::mat4 m = glm::translate(glm::mat4(1.0f), glm::vec3(at.x, spec_.ground_y - c.base * p.scale, at.y));
    m = glm::rotate(m, yaw, glm::vec3(0.0f, 1.0f, 0.0f));
    return glm::scale(m, glm::vec3(p.scale));
}

void Crowd::place(uint64_t frame, std::span<Object> objects, std::span<uint32_t> pose_first) const
{
    assert(objects.size() == plans_.size() && pose_first.size() == plans_.size());
    for (uint32_t i = 0; i < size(); ++i) {
        const InstancePlan& p = plans_[i];
        const CrowdCharacter& c = assets_.characters[p.character];
        const CrowdAnimation& clip = assets_.animations[p.clip];
        Object& o = objects[i];
        o.transform = transformAt(i, frame);
        o.world_bounds = transformAabb(o.transform, clip.bounds);
        o.mesh = c.mesh;
        o.color = p.color;
        pose_first[i] = clip.first_pose + poseSample(clip, clipTime(i, frame)) * c.joints;
    }
}

}  // namespace tessera
