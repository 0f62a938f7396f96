#include "crowd/animation.h"

#include <algorithm>
#include <cassert>
#include <cmath>

#include <glm/gtc/matrix_transform.hpp>

namespace tessera {
namespace {

glm::quat toQuat(const glm::vec4& v) { return glm::quat(v.w, v.x, v.y, v.z); }
glm::vec4 fromQuat(const glm::quat& q) { return glm::vec4(q.x, q.y, q.z, q.w); }

// Spherical interpolation on the shorter arc, as glTF asks; nearly equal keys interpolate
// linearly (the slerp's sine would divide by almost zero).
glm::vec4 slerpRotation(const glm::vec4& a, const glm::vec4& b, float u)
{
    glm::quat qa = toQuat(a), qb = toQuat(b);
    float cos_theta = glm::dot(qa, qb);
    if (cos_theta < 0.0f) qb = -qb, cos_theta = -cos_theta;
    glm::quat q;
    if (cos_theta > 0.9995f) {
        q = qa * (1.0f - u) + qb * u;
    } else {
        float theta = std::acos(cos_theta);
        float s = std::sin(theta);
        q = qa * (std::sin((1.0f - u) * theta) / s) + qb * (std::sin(u * theta) / s);
    }
    return fromQuat(glm::normalize(q));
}

glm::vec4 normalizedIfRotation(const AnimationChannel& channel, const glm::vec4& v)
{
    return channel.path == ChannelPath::Rotation ? fromQuat(glm::normalize(toQuat(v))) : v;
}

float loopTime(float time, float duration)
{
    if (!(duration > 0.0f)) return 0.0f;
    float t = std::fmod(time, duration);
    return t < 0.0f ? t + duration : t;
}

glm::mat4 localMatrix(const JointPose& pose)
{
    glm::mat4 m = glm::mat4_cast(pose.rotation);
    m[0] *= pose.scale.x;
    m[1] *= pose.scale.y;
    m[2] *= pose.scale.z;
    m[3] = glm::vec4(pose.translation, 1.0f);
    return m;
}

}  // namespace

glm::vec4 sampleChannel(const AnimationChannel& channel, float time)
{
    const auto& times = channel.times;
    bool cubic = channel.interpolation == Interpolation::CubicSpline;
    auto value = [&](size_t key) { return channel.values[cubic ? 3 * key + 1 : key]; };
    assert(!times.empty());
    if (time <= times.front()) return normalizedIfRotation(channel, value(0));
    if (time >= times.back()) return normalizedIfRotation(channel, value(times.size() - 1));
    size_t k = size_t(std::upper_bound(times.begin(), times.end(), time) - times.begin()) - 1;  // times[k] <= time < times[k + 1]
    float dt = times[k + 1] - times[k];
    float u = (time - times[k]) / dt;
    switch (channel.interpolation) {
    case Interpolation::Step:
        return value(k);
    case Interpolation::Linear:
        if (channel.path == ChannelPath::Rotation) return slerpRotation(value(k), value(k + 1), u);
        return value(k) * (1.0f - u) + value(k + 1) * u;
    case Interpolation::CubicSpline: {
        // Hermite: p0 and p1 the keys' values, m0 key k's out-tangent, m1 key k + 1's in-tangent,
        // both scaled by the interval (glTF 2.0, appendix C).
        glm::vec4 p0 = channel.values[3 * k + 1], m0 = channel.values[3 * k + 2] * dt;
        glm::vec4 p1 = channel.values[3 * (k + 1) + 1], m1 = channel.values[3 * (k + 1)] * dt;
        float u2 = u * u, u3 = u2 * u;
        glm::vec4 p = (2.0f * u3 - 3.0f * u2 + 1.0f) * p0 + (u3 - 2.0f * u2 + u) * m0 + (-2.0f * u3 + 3.0f * u2) * p1 +
                      (u3 - u2) * m1;
        return normalizedIfRotation(channel, p);
    }
    }
    return value(k);
}

void evaluatePose(const Character& character, uint32_t animation, float time, std::vector<JointPose>& out)
{
    assert(animation < character.animations.size());
    const Animation& clip = character.animations[animation];
    out.resize(character.joints.size());
    for (size_t j = 0; j < out.size(); ++j) out[j] = character.joints[j].rest;
    float t = loopTime(time, clip.duration);
    for (const AnimationChannel& channel : clip.channels) {
        glm::vec4 v = sampleChannel(channel, t);
        JointPose& pose = out[channel.joint];
        switch (channel.path) {
        case ChannelPath::Translation: pose.translation = glm::vec3(v); break;
        case ChannelPath::Rotation: pose.rotation = toQuat(v); break;
        case ChannelPath::Scale: pose.scale = glm::vec3(v); break;
        }
    }
}

void skinningMatrices(const Character& character, std::span<const JointPose> pose, std::vector<glm::mat4>& out)
{
    assert(pose.size() == character.joints.size());
    size_t n = character.joints.size();
    out.resize(n);
    // Globals first (parents come before children), then each times its inverse bind.
    for (size_t j = 0; j < n; ++j) {
        const Joint& joint = character.joints[j];
        glm::mat4 parent = joint.parent < 0 ? joint.root_parent : out[size_t(joint.parent)];
        out[j] = parent * localMatrix(pose[j]);
    }
    std::vector<glm::mat4> globals(out);
    for (size_t j = 0; j < n; ++j) out[j] = globals[j] * character.joints[j].inverse_bind;
}

Vertex skinVertex(const Vertex& vertex, const SkinWeights& skin, std::span<const glm::mat4> matrices)
{
    glm::mat4 m(0.0f);
    for (uint32_t k = 0; k < kMaxJointInfluences; ++k)
        if (skin.weights[k] != 0.0f) m += matrices[skin.joints[k]] * skin.weights[k];
    Vertex out;
    out.position = glm::vec3(m * glm::vec4(vertex.position, 1.0f));
    glm::vec3 n = glm::mat3(m) * vertex.normal;
    float len = glm::length(n);
    out.normal = len > 0.0f ? n / len : vertex.normal;
    return out;
}

}  // namespace tessera
