// The animations of a glTF character: the channels that move its joints.
#include <algorithm>
#include <cmath>
#include <optional>
#include <set>
#include <utility>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "loaders/gltf_character_parts.h"

namespace tessera::gltf_character {
namespace {

const AccessorRule kTimesRule{TINYGLTF_TYPE_SCALAR, kFloat, Normalized::Either};
const AccessorRule kVectorRule{TINYGLTF_TYPE_VEC3, kFloat, Normalized::Either};
const AccessorRule kRotationRule{TINYGLTF_TYPE_VEC4, kFloat | kByte | kUnsignedByte | kShort | kUnsignedShort, Normalized::Required};

// Channels left out, by why (one warning each).
struct Ignored {
    size_t morph = 0;      // "weights" channels
    size_t not_joint = 0;  // of nodes that are not joints of the skin
    size_t other = 0;      // unknown paths, or no node
};

std::optional<ChannelPath> channelPath(const std::string& path)
{
    if (path == "translation") return ChannelPath::Translation;
    if (path == "rotation") return ChannelPath::Rotation;
    if (path == "scale") return ChannelPath::Scale;
    return std::nullopt;
}

Interpolation interpolation(const Context& context, const std::string& name, const std::string& what)
{
    if (name.empty() || name == "LINEAR") return Interpolation::Linear;
    if (name == "STEP") return Interpolation::Step;
    if (name == "CUBICSPLINE") return Interpolation::CubicSpline;
    context.fail(fmt::format("{} has unknown interpolation \"{}\"", what, name));
}

std::vector<float> keyTimes(Context& context, int input, const std::string& what)
{
    const AccessorValues& times = readAccessor(context, input, kTimesRule, what + " input");
    std::vector<float> out;
    out.reserve(times.count);
    for (size_t k = 0; k < times.count; ++k) {
        auto t = float(times.values[k]);
        if (!std::isfinite(t)) context.fail(fmt::format("{}: key time {} is not finite", what, k));
        if (t < 0.0f) context.fail(fmt::format("{}: key time {} is negative ({})", what, k, t));
        if (k > 0 && !(t > out.back()))
            context.fail(fmt::format("{}: key times are not increasing (key {} at {} s after {} s)", what, k, t, out.back()));
        out.push_back(t);
    }
    return out;
}

std::vector<glm::vec4> keyValues(Context& context, int output, ChannelPath path, Interpolation interpolation, size_t keys,
                                 const std::string& what)
{
    bool rotation = path == ChannelPath::Rotation;
    const AccessorValues& values = readAccessor(context, output, rotation ? kRotationRule : kVectorRule, what + " output");
    size_t per_key = interpolation == Interpolation::CubicSpline ? 3 : 1;
    if (values.count != keys * per_key)
        context.fail(fmt::format("{} has {} output values for {} keys ({} a key)", what, values.count, keys, per_key));
    std::vector<glm::vec4> out(values.count, glm::vec4(0.0f));
    for (size_t i = 0; i < values.count; ++i) {
        for (size_t c = 0; c < values.components; ++c) out[i][int(c)] = float(values.at(i, c));
        if (!std::isfinite(out[i].x) || !std::isfinite(out[i].y) || !std::isfinite(out[i].z) || !std::isfinite(out[i].w))
            context.fail(fmt::format("{}: output value {} is not finite", what, i));
        bool tangent = per_key == 3 && i % 3 != 1;
        if (!rotation || tangent) continue;
        float length = glm::length(out[i]);
        if (!(length > 1e-6f)) context.fail(fmt::format("{}: output rotation {} has zero length", what, i));
        out[i] /= length;  // float and quantized files round
    }
    context.charge(values.count * sizeof(glm::vec4) + keys * sizeof(float), what);
    return out;
}

class AnimationReader {
public:
    AnimationReader(Context& context, const Skeleton& skeleton) : context_(context), skeleton_(skeleton) {}

    Animation read(size_t index)
    {
        const tinygltf::Animation& animation = context_.model.animations[index];
        Animation out;
        out.name = animation.name.empty() ? fmt::format("animation {}", index) : animation.name;
        std::set<std::pair<size_t, ChannelPath>> targets;
        for (size_t c = 0; c < animation.channels.size(); ++c) {
            std::string what = fmt::format("animation {} channel {}", index, c);
            std::optional<AnimationChannel> channel = readChannel(animation, animation.channels[c], targets, what);
            if (!channel) continue;
            out.duration = std::max(out.duration, channel->times.back());
            out.channels.push_back(std::move(*channel));
        }
        return out;
    }

    void finish() const
    {
        if (ignored_.morph > 0) spdlog::warn("{}: ignored {} animation channels of morph target weights", context_.source, ignored_.morph);
        if (ignored_.not_joint > 0)
            spdlog::warn("{}: ignored {} animation channels of nodes that are not joints of the character's skin", context_.source,
                         ignored_.not_joint);
        if (ignored_.other > 0)
            spdlog::warn("{}: ignored {} animation channels without a node or of unknown paths", context_.source, ignored_.other);
    }

private:
    Context& context_;
    const Skeleton& skeleton_;
    Ignored ignored_;

    // The channel, or none where it is ignored.
    std::optional<AnimationChannel> readChannel(const tinygltf::Animation& animation, const tinygltf::AnimationChannel& channel,
                                                std::set<std::pair<size_t, ChannelPath>>& targets, const std::string& what)
    {
        if (channel.target_node == -1) {
            ++ignored_.other;
            return std::nullopt;
        }
        size_t node = checkedIndex(context_, channel.target_node, context_.model.nodes.size(), what + " target node");
        if (channel.target_path == "weights") {
            ++ignored_.morph;
            return std::nullopt;
        }
        std::optional<ChannelPath> path = channelPath(channel.target_path);
        if (!path) {
            ++ignored_.other;
            return std::nullopt;
        }
        if (!context_.model.nodes[node].matrix.empty())
            context_.fail(fmt::format("{} animates node {}, which has a matrix (glTF forbids that)", what, node));
        if (!targets.insert({node, *path}).second)
            context_.fail(fmt::format("{} animates the {} of node {} a second time in one animation", what, channel.target_path, node));
        int joint = skeleton_.joint_of_node[node];
        if (joint < 0) {
            ++ignored_.not_joint;
            return std::nullopt;
        }
        size_t s = checkedIndex(context_, channel.sampler, animation.samplers.size(), what + " sampler");
        const tinygltf::AnimationSampler& sampler = animation.samplers[s];
        AnimationChannel out;
        out.joint = uint32_t(joint);
        out.path = *path;
        out.interpolation = interpolation(context_, sampler.interpolation, what);
        out.times = keyTimes(context_, sampler.input, what);
        out.values = keyValues(context_, sampler.output, out.path, out.interpolation, out.times.size(), what);
        return out;
    }
};

}  // namespace

std::vector<Animation> readAnimations(Context& context, const Skeleton& skeleton)
{
    std::vector<Animation> out;
    AnimationReader reader(context, skeleton);
    for (size_t a = 0; a < context.model.animations.size(); ++a) out.push_back(reader.read(a));
    reader.finish();
    if (out.empty()) out.push_back(Animation{"rest", 0.0f, {}});
    return out;
}

}  // namespace tessera::gltf_character
