#include "crowd/procedural_body.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <limits>
#include <numbers>

#include <glm/gtc/matrix_transform.hpp>

namespace tessera {
namespace {

constexpr float kPi = std::numbers::pi_v<float>;
// How far a joint's blend reaches either side of its node: a joint's skin bends over about its
// own thickness, and never past the middle of a stretch.
constexpr float kBlendFraction = 0.3f;  // of the shorter stretch beside the node
constexpr float kBlendRadii = 1.5f;     // of the section's larger radius at the node

// One cross-section of a tube as it is tessellated: a ring of vertices, or a pole closing an end.
struct Station {
    glm::vec3 center{0.0f};
    glm::vec3 tangent{0.0f, 0.0f, 1.0f};
    glm::vec2 radius{0.0f};
    float u = 0.0f;  // arc length along the nodes from the first; negative in the start cap
    bool pole = false;
};

// Where the skinning joint changes along a tube: from `from` to `to`, blended over [u - h, u + h].
struct Boundary {
    float u = 0.0f;
    float half_width = 0.0f;
    uint32_t from = 0;
    uint32_t to = 0;
};

float smoothStep(float x)
{
    x = std::clamp(x, 0.0f, 1.0f);
    return x * x * (3.0f - 2.0f * x);
}

// The polyline through a tube's nodes: each stretch's direction and length, each node's arc length.
struct TubePath {
    std::vector<glm::vec3> direction;
    std::vector<float> length;
    std::vector<float> node_u;
    std::vector<float> node_radius;

    size_t stretches() const { return length.size(); }

    // Half the width of the blend around node `i`.
    float halfWidth(size_t i) const
    {
        float stretch = i == 0 ? length.front() : i == stretches() ? length.back() : std::min(length[i - 1], length[i]);
        return std::min(kBlendFraction * stretch, kBlendRadii * node_radius[i]);
    }

    // The axis direction at arc length u in stretch i: the stretch's own, turning smoothly into
    // the neighbouring stretch's near a node, so that rings do not fold into each other at bends.
    glm::vec3 tangentAt(size_t i, float u) const
    {
        if (i > 0 && u - node_u[i] < halfWidth(i)) return turning(i, u);
        if (i + 1 < stretches() && node_u[i + 1] - u < halfWidth(i + 1)) return turning(i + 1, u);
        return direction[i];
    }

    // From the direction before interior node i to the one after it, over its blend.
    glm::vec3 turning(size_t i, float u) const
    {
        float h = halfWidth(i);
        return glm::normalize(glm::mix(direction[i - 1], direction[i], smoothStep((u - node_u[i] + h) / (2.0f * h))));
    }
};

TubePath tubePath(const TubeShape& shape)
{
    TubePath path;
    path.node_u.push_back(0.0f);
    for (const TubeNode& node : shape.nodes) path.node_radius.push_back(std::max(node.radius.x, node.radius.y));
    for (size_t i = 0; i + 1 < shape.nodes.size(); ++i) {
        glm::vec3 d = shape.nodes[i + 1].center - shape.nodes[i].center;
        float len = glm::length(d);
        assert(len > 0.0f);
        path.direction.push_back(d / len);
        path.length.push_back(len);
        path.node_u.push_back(path.node_u.back() + len);
    }
    if (path.direction.empty()) path.direction.push_back(glm::normalize(shape.axis));
    return path;
}

uint32_t capRings(const TubeShape& shape) { return std::max(2u, shape.around / 4); }

// A rounded end: rings shrinking as a quarter ellipse from the end node to a pole `cap` beyond it,
// in order from the node outwards (the node's own ring not included).
void addCap(const TubeShape& shape, const TubeNode& node, glm::vec3 outwards, float node_u, float cap, float u_sign,
            std::vector<Station>& cap_stations)
{
    uint32_t rings = capRings(shape);
    glm::vec3 tangent = outwards * u_sign;
    for (uint32_t k = rings - 1; k >= 1; --k) {
        float phi = 0.5f * kPi * float(k) / float(rings);
        float reach = cap * std::cos(phi);
        glm::vec2 radius = node.radius * std::sin(phi);
        cap_stations.push_back({node.center + outwards * reach, tangent, radius, node_u + u_sign * reach});
    }
    cap_stations.push_back({node.center + outwards * cap, tangent, glm::vec2(0.0f), node_u + u_sign * cap, true});
}

// The stations from the start pole to the end pole, and the station of each node.
std::vector<Station> tubeStations(const TubeShape& shape, const TubePath& path, std::vector<size_t>& node_station)
{
    const auto& nodes = shape.nodes;
    std::vector<Station> start_cap;
    addCap(shape, nodes.front(), -path.direction.front(), 0.0f, shape.start_cap, -1.0f, start_cap);
    std::vector<Station> stations(start_cap.rbegin(), start_cap.rend());

    node_station.assign(1, stations.size());
    stations.push_back({nodes.front().center, path.direction.front(), nodes.front().radius, 0.0f, false});
    for (size_t i = 0; i < path.stretches(); ++i) {
        uint32_t steps = std::max(1u, static_cast<uint32_t>(std::ceil(path.length[i] / shape.ring_spacing)));
        for (uint32_t j = 1; j <= steps; ++j) {
            bool at_node = j == steps;
            float f = float(j) / float(steps);
            float u = at_node ? path.node_u[i + 1] : path.node_u[i] + f * path.length[i];
            glm::vec3 center = at_node ? nodes[i + 1].center : glm::mix(nodes[i].center, nodes[i + 1].center, f);
            glm::vec2 radius = at_node ? nodes[i + 1].radius : glm::mix(nodes[i].radius, nodes[i + 1].radius, f);
            stations.push_back({center, path.tangentAt(i, u), radius, u, false});
        }
        node_station.push_back(stations.size() - 1);
    }
    addCap(shape, nodes.back(), path.direction.back(), path.node_u.back(), shape.end_cap, 1.0f, stations);
    return stations;
}

// How a tube is skinned: the joint its start follows, and where the joint changes further on.
struct SkinPlan {
    uint32_t start_joint = 0;
    std::vector<Boundary> boundaries;
};

SkinPlan skinPlan(const TubeShape& shape, const TubePath& path)
{
    const auto& nodes = shape.nodes;
    SkinPlan plan{nodes.front().joint, {}};
    if (nodes.size() < 2) return plan;
    if (shape.blend_joint >= 0 && uint32_t(shape.blend_joint) != nodes.front().joint) {
        plan.start_joint = uint32_t(shape.blend_joint);
        plan.boundaries.push_back({0.0f, path.halfWidth(0), plan.start_joint, nodes.front().joint});
    }
    for (size_t i = 1; i < nodes.size(); ++i)
        if (nodes[i].joint != nodes[i - 1].joint)
            plan.boundaries.push_back({path.node_u[i], path.halfWidth(i), nodes[i - 1].joint, nodes[i].joint});
    return plan;
}

SkinWeights rigid(uint32_t joint)
{
    SkinWeights skin;
    skin.joints[0] = static_cast<uint16_t>(joint);
    return skin;
}

// The weights at arc length u: the joint of the stretch, blended across the boundary u lies in.
SkinWeights skinAt(const SkinPlan& plan, float u)
{
    uint32_t current = plan.start_joint;
    for (const Boundary& b : plan.boundaries) {
        if (u < b.u - b.half_width) break;
        if (u <= b.u + b.half_width) {
            float a = smoothStep((u - (b.u - b.half_width)) / (2.0f * b.half_width));
            if (a <= 0.0f) return rigid(b.from);
            if (a >= 1.0f) return rigid(b.to);
            SkinWeights skin = rigid(b.from);
            skin.joints[1] = static_cast<uint16_t>(b.to);
            skin.weights[0] = 1.0f - a;
            skin.weights[1] = a;
            return skin;
        }
        current = b.to;
    }
    return rigid(current);
}

// Every station's vertex positions (one for a pole).
std::vector<std::vector<glm::vec3>> ringPositions(const TubeShape& shape, std::span<const Station> stations)
{
    std::vector<glm::vec2> circle(shape.around);
    for (uint32_t k = 0; k < shape.around; ++k) {
        float theta = 2.0f * kPi * float(k) / float(shape.around);
        circle[k] = {std::cos(theta), std::sin(theta)};
    }
    std::vector<std::vector<glm::vec3>> rings;
    rings.reserve(stations.size());
    for (const Station& s : stations) {
        if (s.pole) {
            rings.push_back({s.center});
            continue;
        }
        glm::vec3 side = glm::normalize(shape.side - glm::dot(shape.side, s.tangent) * s.tangent);
        glm::vec3 across = glm::cross(s.tangent, side);
        std::vector<glm::vec3>& ring = rings.emplace_back(shape.around);
        for (uint32_t k = 0; k < shape.around; ++k)
            ring[k] = s.center + side * (s.radius.x * circle[k].x) + across * (s.radius.y * circle[k].y);
    }
    return rings;
}

// Normals from central differences over the whole tube, computed once per station so that the
// two copies of a seam ring get the same bits; a pole's normal points away from its ring.
std::vector<std::vector<glm::vec3>> ringNormals(std::span<const Station> stations,
                                                const std::vector<std::vector<glm::vec3>>& rings)
{
    std::vector<std::vector<glm::vec3>> normals(rings.size());
    auto at = [&](size_t s, size_t k) { return rings[s].size() == 1 ? rings[s][0] : rings[s][k]; };
    for (size_t s = 0; s < rings.size(); ++s) {
        if (stations[s].pole) {
            normals[s] = {glm::normalize(stations[s].center - stations[s == 0 ? 1 : s - 1].center)};
            continue;
        }
        size_t n = rings[s].size();
        normals[s].resize(n);
        for (size_t k = 0; k < n; ++k) {
            glm::vec3 d_theta = rings[s][(k + 1) % n] - rings[s][(k + n - 1) % n];
            glm::vec3 d_u = at(s + 1, k) - at(s - 1, k);
            normals[s][k] = glm::normalize(glm::cross(d_theta, d_u));
        }
    }
    return normals;
}

std::string sideName(std::string_view name, BodySide side)
{
    std::string out(name);
    if (side == BodySide::Left) out += "_l";
    if (side == BodySide::Right) out += "_r";
    return out;
}

}  // namespace

uint32_t CharacterBuilder::addJoint(std::string name, int32_t parent, glm::vec3 position)
{
    assert(parent < int32_t(joints_.size()));
    assert(parent >= 0 || position == glm::vec3(0.0f));
    Joint joint;
    joint.name = std::move(name);
    joint.parent = parent;
    joints_.push_back(std::move(joint));
    positions_.push_back(position);
    return static_cast<uint32_t>(joints_.size() - 1);
}

// A tube tessellated: its stations from pole to pole, each one's vertices and weights.
struct CharacterBuilder::TubeSurface {
    std::vector<Station> stations;
    std::vector<size_t> node_station;  // the station of each node
    std::vector<std::vector<glm::vec3>> positions, normals;
    std::vector<SkinWeights> skin;
    uint32_t around = 0;
};

void CharacterBuilder::addTube(const TubeShape& shape)
{
    assert(!shape.nodes.empty() && shape.around >= 8 && shape.around % 4 == 0);
    assert(shape.start_cap > 0.0f && shape.end_cap > 0.0f && shape.ring_spacing > 0.0f);
    TubeSurface surface;
    TubePath path = tubePath(shape);
    surface.stations = tubeStations(shape, path, surface.node_station);
    surface.positions = ringPositions(shape, surface.stations);
    surface.normals = ringNormals(surface.stations, surface.positions);
    SkinPlan skin_plan = skinPlan(shape, path);
    for (const Station& station : surface.stations) surface.skin.push_back(skinAt(skin_plan, station.u));
    surface.around = shape.around;
    // One chart per run of stations between seams, each sharing its last ring with the next.
    size_t first = 0;
    for (size_t i = 1; i + 1 < shape.nodes.size(); ++i) {
        if (!shape.nodes[i].seam) continue;
        appendChart(surface, first, surface.node_station[i]);
        first = surface.node_station[i];
    }
    appendChart(surface, first, surface.stations.size() - 1);
}

void CharacterBuilder::appendChart(const TubeSurface& surface, size_t first, size_t last)
{
    uint32_t chart = next_chart_++;
    std::vector<uint32_t> start;  // the first vertex of each station of the run
    for (size_t s = first; s <= last; ++s) {
        start.push_back(static_cast<uint32_t>(vertices_.size()));
        for (size_t k = 0; k < surface.positions[s].size(); ++k) {
            vertices_.push_back({surface.positions[s][k], surface.normals[s][k]});
            skin_.push_back(surface.skin[s]);
            chart_.push_back(chart);
        }
    }
    for (size_t s = first; s < last; ++s) {
        uint32_t a = start[s - first], b = start[s + 1 - first];
        for (uint32_t k = 0; k < surface.around; ++k) {
            uint32_t k1 = (k + 1) % surface.around;
            if (surface.stations[s].pole) {
                indices_.insert(indices_.end(), {a, b + k1, b + k});
            } else if (surface.stations[s + 1].pole) {
                indices_.insert(indices_.end(), {a + k, a + k1, b});
            } else {
                indices_.insert(indices_.end(), {a + k, a + k1, b + k1});
                indices_.insert(indices_.end(), {a + k, b + k1, b + k});
            }
        }
    }
}

void CharacterBuilder::addEllipsoid(glm::vec3 center, glm::vec3 half_extents, glm::vec3 axis, glm::vec3 side,
                                    uint32_t joint, uint32_t around)
{
    TubeShape shape;
    shape.nodes = {{center, glm::vec2(half_extents), joint, false}};
    shape.side = side;
    shape.axis = axis;
    shape.start_cap = shape.end_cap = half_extents.z;
    shape.around = around;
    addTube(shape);
}

std::vector<uint32_t> CharacterBuilder::addLimb(uint32_t parent, const LimbShape& shape, BodySide side)
{
    assert(shape.nodes.size() >= 2);
    std::vector<uint32_t> added;
    TubeShape tube;
    tube.side = onSide(shape.side, side);
    tube.start_cap = shape.start_cap;
    tube.end_cap = shape.end_cap;
    tube.around = shape.around;
    tube.ring_spacing = shape.ring_spacing;
    if (shape.blend_parent && !shape.nodes.front().joint.empty()) tube.blend_joint = int32_t(parent);
    uint32_t current = parent;
    uint32_t ordinal = 0;  // joint changes along the tube so far
    for (size_t i = 0; i < shape.nodes.size(); ++i) {
        const LimbNode& node = shape.nodes[i];
        glm::vec3 position = onSide(node.position, side);
        bool starts_joint = !node.joint.empty();
        if (starts_joint) {
            current = addJoint(sideName(node.joint, side), int32_t(current), position);
            added.push_back(current);
            if (i > 0) ++ordinal;
        }
        bool seam = starts_joint && i > 0 && shape.seam_every > 0 && ordinal % shape.seam_every == 0;
        tube.nodes.push_back({position + onSide(node.shift, side), node.radius, current, seam});
    }
    addTube(tube);
    return added;
}

Character CharacterBuilder::finish(std::string name, uint32_t color) const
{
    Character c;
    c.name = std::move(name);
    c.color = color;
    float lowest = std::numeric_limits<float>::max();
    for (const Vertex& v : vertices_) lowest = std::min(lowest, v.position.y);
    glm::vec3 lift(0.0f, -lowest, 0.0f);
    c.vertices = vertices_;
    for (Vertex& v : c.vertices) v.position += lift;
    c.indices = indices_;
    c.skin = skin_;
    c.chart = chart_;
    c.joints = joints_;
    // The root stays at the origin; everything below it rises with the mesh.
    auto lifted = [&](size_t j) { return joints_[j].parent < 0 ? positions_[j] : positions_[j] + lift; };
    std::vector<glm::mat4> global(joints_.size());
    for (size_t j = 0; j < joints_.size(); ++j) {
        Joint& joint = c.joints[j];
        bool root = joint.parent < 0;
        joint.rest.translation = root ? lifted(j) : lifted(j) - lifted(size_t(joint.parent));
        global[j] = glm::translate(root ? joint.root_parent : global[size_t(joint.parent)], joint.rest.translation);
        joint.inverse_bind = glm::inverse(global[j]);
    }
    return c;
}

}  // namespace tessera
