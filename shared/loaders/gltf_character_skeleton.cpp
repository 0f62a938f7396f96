// The skeleton of a glTF skin: its joints parents-first, their rest poses, inverse binds and
// what lies above the roots.
#include <cmath>

#include <fmt/format.h>
#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/quaternion.hpp>
#include <glm/gtc/type_ptr.hpp>

#include "loaders/gltf_character_parts.h"

namespace tessera::gltf_character {
namespace {

// Matrices within this of a rotation-and-scale pass as one (float-written files round).
constexpr double kDecomposeTolerance = 1e-4;

struct Trs {
    glm::dvec3 translation{0.0};
    glm::dquat rotation{1.0, 0.0, 0.0, 0.0};
    glm::dvec3 scale{1.0};
};

bool finite(const glm::dmat4& m)
{
    for (int c = 0; c < 4; ++c) {
        for (int r = 0; r < 4; ++r) {
            if (!std::isfinite(m[c][r])) return false;
        }
    }
    return true;
}

// A node's translation, rotation and scale as the file gives them (it has no matrix).
Trs nodeTrs(const Context& context, int node)
{
    const tinygltf::Node& n = context.model.nodes[size_t(node)];
    auto check = [&](const std::vector<double>& values, size_t size, const char* name) {
        if (!values.empty() && values.size() != size)
            context.fail(fmt::format("node {} {} has {} numbers, not {}", node, name, values.size(), size));
        for (double v : values) {
            if (!std::isfinite(v)) context.fail(fmt::format("node {} {} is not finite", node, name));
        }
        return !values.empty();
    };
    Trs trs;
    if (check(n.translation, 3, "translation")) trs.translation = glm::make_vec3(n.translation.data());
    if (check(n.scale, 3, "scale")) trs.scale = glm::make_vec3(n.scale.data());
    if (check(n.rotation, 4, "rotation")) {
        glm::dquat q(n.rotation[3], n.rotation[0], n.rotation[1], n.rotation[2]);  // the file has x, y, z, w
        double length = glm::length(q);
        if (!(length > 1e-12)) context.fail(fmt::format("node {} rotation is not a rotation (zero length)", node));
        trs.rotation = q / length;
    }
    return trs;
}

glm::dmat4 trsMatrix(const Trs& trs)
{
    return glm::scale(glm::translate(glm::dmat4(1.0), trs.translation) * glm::mat4_cast(trs.rotation), trs.scale);
}

// Splits an affine matrix into T * R * S; fails where it is none (shear, projection, zero scale).
Trs decompose(const Context& context, const glm::dmat4& m, int node)
{
    auto notTrs = [&](const char* why) {
        context.fail(fmt::format("joint node {} has a matrix that is not a translation, rotation and scale ({})", node, why));
    };
    if (std::abs(m[0][3]) > kDecomposeTolerance || std::abs(m[1][3]) > kDecomposeTolerance ||
        std::abs(m[2][3]) > kDecomposeTolerance || std::abs(m[3][3] - 1.0) > kDecomposeTolerance)
        notTrs("it is not affine");
    glm::dmat3 linear(m);
    Trs trs;
    trs.translation = glm::dvec3(m[3]);
    trs.scale = glm::dvec3(glm::length(linear[0]), glm::length(linear[1]), glm::length(linear[2]));
    if (!(trs.scale.x > 1e-12 && trs.scale.y > 1e-12 && trs.scale.z > 1e-12)) notTrs("a scale is zero");
    if (glm::determinant(linear) < 0.0) trs.scale.x = -trs.scale.x;  // a mirror: one negative scale
    glm::dmat3 rotation(linear[0] / trs.scale.x, linear[1] / trs.scale.y, linear[2] / trs.scale.z);
    glm::dmat3 error = glm::transpose(rotation) * rotation - glm::dmat3(1.0);
    for (int c = 0; c < 3; ++c) {
        for (int r = 0; r < 3; ++r) {
            if (std::abs(error[c][r]) > kDecomposeTolerance) notTrs("it shears");
        }
    }
    trs.rotation = glm::normalize(glm::quat_cast(rotation));
    return trs;
}

JointPose restPose(const Context& context, int node)
{
    bool has_matrix = !context.model.nodes[size_t(node)].matrix.empty();
    Trs trs = has_matrix ? decompose(context, localTransform(context, node), node) : nodeTrs(context, node);
    JointPose pose;
    pose.translation = glm::vec3(trs.translation);
    pose.rotation = glm::quat(trs.rotation);
    pose.scale = glm::vec3(trs.scale);
    return pose;
}

// The product of the local transforms from the root of `node`'s tree down to `node`.
glm::dmat4 globalTransform(const Context& context, int node)
{
    glm::dmat4 m = localTransform(context, node);
    for (int a = context.parents[size_t(node)]; a >= 0; a = context.parents[size_t(a)]) m = localTransform(context, a) * m;
    return m;
}

// By position in the skin's joints array: the position of the nearest joint above, or -1.
// `slot_of_node` gives each node's position in the array, -1 for nodes that are not joints.
std::vector<int> jointParents(const Context& context, const tinygltf::Skin& skin, const std::vector<int>& slot_of_node, int skin_index)
{
    std::vector<int> parents(skin.joints.size(), -1);
    for (size_t s = 0; s < skin.joints.size(); ++s) {
        int outside = -1;  // the first node above that is not a joint
        for (int a = context.parents[size_t(skin.joints[s])]; a >= 0; a = context.parents[size_t(a)]) {
            if (slot_of_node[size_t(a)] < 0) {
                if (outside < 0) outside = a;
                continue;
            }
            if (outside >= 0)
                context.fail(fmt::format("skin {}: joint outside the skeleton: node {}, between joint nodes {} and {}, is not one "
                                         "of the skin's joints",
                                         skin_index, outside, skin.joints[s], a));
            parents[s] = slot_of_node[size_t(a)];
            break;
        }
    }
    return parents;
}

// The positions of the skin's joints in an order with parents before children, keeping the
// skin's own order where it already is so.
std::vector<size_t> parentsFirst(const std::vector<int>& parents)
{
    std::vector<size_t> order;
    std::vector<bool> placed(parents.size(), false);
    std::vector<size_t> chain;
    for (size_t s = 0; s < parents.size(); ++s) {
        chain.clear();
        for (int j = int(s); j >= 0 && !placed[size_t(j)]; j = parents[size_t(j)]) chain.push_back(size_t(j));
        for (auto it = chain.rbegin(); it != chain.rend(); ++it) {
            placed[*it] = true;
            order.push_back(*it);
        }
    }
    return order;
}

// By position in the skin's joints array.
std::vector<glm::mat4> inverseBinds(Context& context, const tinygltf::Skin& skin, int skin_index)
{
    std::vector<glm::mat4> out(skin.joints.size(), glm::mat4(1.0f));
    if (skin.inverseBindMatrices == -1) return out;
    std::string what = fmt::format("skin {} inverseBindMatrices", skin_index);
    const AccessorValues& matrices =
        readAccessor(context, skin.inverseBindMatrices, {TINYGLTF_TYPE_MAT4, kFloat, Normalized::Either}, what);
    if (matrices.count < out.size())
        context.fail(fmt::format("{} holds {} matrices for {} joints", what, matrices.count, out.size()));
    for (size_t j = 0; j < out.size(); ++j) {
        for (size_t k = 0; k < 16; ++k) out[j][int(k / 4)][int(k % 4)] = float(matrices.at(j, k));  // column-major
    }
    return out;
}

// By node: the node's position in the skin's joints array, -1 for nodes that are not joints.
std::vector<int> jointSlots(const Context& context, const tinygltf::Skin& skin, int skin_index)
{
    if (skin.joints.empty()) context.fail(fmt::format("skin {} has no joints", skin_index));
    if (skin.joints.size() > kMaxJoints)
        context.fail(fmt::format("skin {} has {} joints, more than the {} a character may have", skin_index, skin.joints.size(), kMaxJoints));
    std::vector<int> slot_of_node(context.model.nodes.size(), -1);
    for (size_t s = 0; s < skin.joints.size(); ++s) {
        size_t node = checkedIndex(context, skin.joints[s], context.model.nodes.size(), fmt::format("skin {} joint {}: node", skin_index, s));
        if (slot_of_node[node] >= 0) context.fail(fmt::format("skin {} lists node {} twice among its joints", skin_index, node));
        slot_of_node[node] = int(s);
    }
    return slot_of_node;
}

}  // namespace

glm::dmat4 localTransform(const Context& context, int node)
{
    const std::vector<double>& matrix = context.model.nodes[size_t(node)].matrix;
    if (matrix.empty()) return trsMatrix(nodeTrs(context, node));
    if (matrix.size() != 16) context.fail(fmt::format("node {} matrix has {} numbers, not 16", node, matrix.size()));
    glm::dmat4 m = glm::make_mat4(matrix.data());
    if (!finite(m)) context.fail(fmt::format("node {} matrix is not finite", node));
    return m;
}

Skeleton readSkeleton(Context& context, int skin_index)
{
    const tinygltf::Skin& skin = context.model.skins[size_t(skin_index)];
    std::vector<int> slot_of_node = jointSlots(context, skin, skin_index);
    std::vector<int> parent_slots = jointParents(context, skin, slot_of_node, skin_index);
    std::vector<size_t> order = parentsFirst(parent_slots);
    std::vector<glm::mat4> inverse_binds = inverseBinds(context, skin, skin_index);
    Skeleton out;
    out.joint_of_node.assign(context.model.nodes.size(), -1);
    out.joint_of_slot.resize(order.size());
    for (size_t j = 0; j < order.size(); ++j) {
        out.joint_of_slot[order[j]] = uint16_t(j);
        out.joint_of_node[size_t(skin.joints[order[j]])] = int(j);
    }
    for (size_t slot : order) {
        int node = skin.joints[slot];
        Joint joint;
        const std::string& name = context.model.nodes[size_t(node)].name;
        joint.name = name.empty() ? fmt::format("node {}", node) : name;
        joint.parent = parent_slots[slot] < 0 ? -1 : int32_t(out.joint_of_slot[size_t(parent_slots[slot])]);
        joint.inverse_bind = inverse_binds[slot];
        joint.rest = restPose(context, node);
        int above = context.parents[size_t(node)];
        if (joint.parent < 0 && above >= 0) joint.root_parent = glm::mat4(globalTransform(context, above));
        out.joints.push_back(std::move(joint));
    }
    return out;
}

}  // namespace tessera::gltf_character
