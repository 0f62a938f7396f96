#include "crowd/character.h"

#include <cmath>

#include "util/error.h"

namespace tessera {
namespace {

bool finite(const glm::vec3& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }
bool finite(const glm::vec4& v) { return finite(glm::vec3(v)) && std::isfinite(v.w); }
bool finite(const glm::mat4& m) { return finite(m[0]) && finite(m[1]) && finite(m[2]) && finite(m[3]); }

void checkMesh(const Character& c, const std::string& source)
{
    size_t n = c.vertices.size();
    if (c.indices.empty() || c.indices.size() % 3 != 0)
        failInput("{}: character '{}' has {} indices, not a positive multiple of 3", source, c.name, c.indices.size());
    if (c.skin.size() != n || c.chart.size() != n)
        failInput("{}: character '{}': skin weights and charts must run parallel to its {} vertices", source, c.name, n);
    for (size_t v = 0; v < n; ++v)
        if (!finite(c.vertices[v].position) || !finite(c.vertices[v].normal))
            failInput("{}: character '{}': vertex {} is not finite", source, c.name, v);
    for (size_t i = 0; i < c.indices.size(); ++i)
        if (c.indices[i] >= n) failInput("{}: character '{}': index {} is {}, past its {} vertices", source, c.name, i, c.indices[i], n);
    for (size_t t = 0; t < c.indices.size(); t += 3) {
        uint32_t chart = c.chart[c.indices[t]];
        if (c.chart[c.indices[t + 1]] != chart || c.chart[c.indices[t + 2]] != chart)
            failInput("{}: character '{}': triangle {} spans two charts", source, c.name, t / 3);
    }
}

void checkSkin(const Character& c, const std::string& source)
{
    for (size_t v = 0; v < c.skin.size(); ++v) {
        const SkinWeights& s = c.skin[v];
        double sum = 0.0;
        for (uint32_t k = 0; k < kMaxJointInfluences; ++k) {
            if (!std::isfinite(s.weights[k]) || s.weights[k] < 0.0f)
                failInput("{}: character '{}': vertex {} has weight {} (weights must be finite and >= 0)", source, c.name, v,
                          s.weights[k]);
            if (s.joints[k] >= c.joints.size())
                failInput("{}: character '{}': vertex {} names joint {}, but the skeleton has {}", source, c.name, v,
                          s.joints[k], c.joints.size());
            sum += s.weights[k];
        }
        if (std::abs(sum - 1.0) > 1e-3)
            failInput("{}: character '{}': vertex {}'s weights sum to {}, not 1", source, c.name, v, sum);
    }
}

void checkSkeleton(const Character& c, const std::string& source)
{
    if (c.joints.empty() || c.joints.size() > kMaxJoints)
        failInput("{}: character '{}' has {} joints (1 to {} are supported)", source, c.name, c.joints.size(), kMaxJoints);
    for (size_t j = 0; j < c.joints.size(); ++j) {
        const Joint& joint = c.joints[j];
        if (joint.parent < -1 || joint.parent >= int32_t(j))
            failInput("{}: character '{}': joint {} ('{}') has parent {}, not an earlier joint", source, c.name, j, joint.name,
                      joint.parent);
        if (!finite(joint.inverse_bind) || !finite(joint.root_parent) || !finite(joint.rest.translation) ||
            !finite(joint.rest.scale) || !finite(glm::vec4(joint.rest.rotation.x, joint.rest.rotation.y, joint.rest.rotation.z, joint.rest.rotation.w)))
            failInput("{}: character '{}': joint {} ('{}') has a transform that is not finite", source, c.name, j, joint.name);
    }
}

void checkAnimations(const Character& c, const std::string& source)
{
    if (c.animations.empty()) failInput("{}: character '{}' has no animation", source, c.name);
    for (const Animation& a : c.animations) {
        if (!std::isfinite(a.duration) || a.duration < 0.0f)
            failInput("{}: character '{}': animation '{}' has duration {}", source, c.name, a.name, a.duration);
        for (size_t i = 0; i < a.channels.size(); ++i) {
            const AnimationChannel& ch = a.channels[i];
            if (ch.joint >= c.joints.size())
                failInput("{}: character '{}': animation '{}' channel {} targets joint {} of {}", source, c.name, a.name, i,
                          ch.joint, c.joints.size());
            if (ch.times.empty()) failInput("{}: character '{}': animation '{}' channel {} has no keys", source, c.name, a.name, i);
            for (size_t k = 0; k < ch.times.size(); ++k)
                if (!std::isfinite(ch.times[k]) || ch.times[k] < 0.0f || (k > 0 && !(ch.times[k] > ch.times[k - 1])))
                    failInput("{}: character '{}': animation '{}' channel {}: key times must be finite, >= 0 and increasing",
                              source, c.name, a.name, i);
            size_t per_key = ch.interpolation == Interpolation::CubicSpline ? 3 : 1;
            if (ch.values.size() != ch.times.size() * per_key)
                failInput("{}: character '{}': animation '{}' channel {} has {} values for {} keys", source, c.name, a.name, i,
                          ch.values.size(), ch.times.size());
            for (const glm::vec4& v : ch.values)
                if (!finite(v)) failInput("{}: character '{}': animation '{}' channel {} has a value that is not finite", source,
                                          c.name, a.name, i);
        }
    }
}

}  // namespace

void validateCharacter(const Character& character, const std::string& source)
{
    checkMesh(character, source);
    checkSkeleton(character, source);
    checkSkin(character, source);
    checkAnimations(character, source);
    if (!std::isfinite(character.walk_speed) || character.walk_speed < 0.0f)
        failInput("{}: character '{}' has walk speed {}", source, character.name, character.walk_speed);
}

}  // namespace tessera
