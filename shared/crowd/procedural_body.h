#pragma once
// What the procedural characters (crowd/procedural_characters.h) are built of: a skeleton
// given by its joints' bind positions, and generalized cylinders ("tubes") through a few
// cross-sections, skinned to the joints they pass and split into charts at seams.
//
// Bind poses have no joint rotations: a joint's global bind transform is the translation to
// its position, so a joint's local axes are the mesh's and clips rotate about mesh-aligned
// axes (X across the body, Y up, Z forwards).

#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <glm/glm.hpp>

#include "crowd/character.h"

namespace tessera {

// One cross-section of a tube.
struct TubeNode {
    glm::vec3 center{0.0f};  // on the tube's axis; mesh space, bind pose
    // Half-extents of the elliptical section: along the tube's side direction, and across it.
    glm::vec2 radius{0.05f};
    uint32_t joint = 0;  // moves the stretch from here to the next node (the last node's: what the end blends into)
    bool seam = false;   // interior nodes: the stretch from here on is a new chart
};

// A closed surface around the polyline through its nodes, rounded beyond both end nodes.
// Skinning: each stretch follows its start node's joint; where the joint changes from one node
// to the next, vertices blend smoothly between the two on either side of the node (over 1.5 times
// the section's radius, or 30% of the shorter stretch beside it if less), so that bending at the
// node neither tears nor creases.
struct TubeShape {
    std::vector<TubeNode> nodes;  // at least one; one node makes an ellipsoid around `axis`
    glm::vec3 side{1.0f, 0.0f, 0.0f};  // where radius.x points, made perpendicular to the axis ring by
                                       // ring; must never lie along the axis
    glm::vec3 axis{0.0f, 0.0f, 1.0f};  // a one-node tube's axis; otherwise unused
    float start_cap = 0.02f;  // how far the rounded start reaches beyond the first node, > 0
    float end_cap = 0.02f;    // how far the rounded end reaches beyond the last node, > 0
    int32_t blend_joint = -1; // the joint the start blends from into the first node's (a limb from its
                              // parent), or -1
    uint32_t around = 12;     // vertices per ring, a multiple of 4, at least 8
    float ring_spacing = 0.04f;  // the longest distance between rings along the axis, > 0
};

// Which side of the body a part is on: left parts are built at +X, right ones mirrored to -X.
enum class BodySide : int8_t { Left = 1, Center = 0, Right = -1 };

// One node of a limb: where the tube passes, and the joint that starts there.
struct LimbNode {
    std::string_view joint;  // a new joint here (a child of the limb's previous one), or "": none
    glm::vec3 position{0.0f};  // left side (mirrored for the right), bind pose
    glm::vec2 radius{0.05f};   // the tube's section here (TubeNode::radius)
    glm::vec3 shift{0.0f};     // the tube passes at position + shift (a wing's chord behind its bones)
};

// A chain of joints with one tube through them.
struct LimbShape {
    std::span<const LimbNode> nodes;  // at least two
    glm::vec3 side{1.0f, 0.0f, 0.0f};  // TubeShape::side, left side
    float start_cap = 0.02f;
    float end_cap = 0.02f;
    uint32_t around = 12;
    float ring_spacing = 0.04f;
    uint32_t seam_every = 1;    // a seam at every seam_every-th joint the tube passes into past its first node; 0: none
    bool blend_parent = true;   // whether the start blends from the limb's parent
};

class CharacterBuilder {
public:
    // Adds a joint at `position` (mesh space, bind pose) under `parent` (-1: a root, which must
    // sit at the origin); returns its index.
    uint32_t addJoint(std::string name, int32_t parent, glm::vec3 position);

    // The bind position of `joint` (< the joints added).
    glm::vec3 jointPosition(uint32_t joint) const { return positions_[joint]; }

    // Adds the surface of `shape`: one chart per run of stretches between seams (a fresh chart
    // id each), its rings' vertices at a seam in both charts, with equal positions, normals and
    // weights. Normals are unit and point outwards; triangles turn counter-clockwise seen from
    // outside.
    void addTube(const TubeShape& shape);

    // Adds an ellipsoid with half-extents (along `side`, across, along `axis`) around `center`,
    // skinned rigidly to `joint`: a one-node tube.
    void addEllipsoid(glm::vec3 center, glm::vec3 half_extents, glm::vec3 axis, glm::vec3 side, uint32_t joint,
                      uint32_t around);

    // Adds the limb's joints under `parent` (named "NAME_l"/"NAME_r" for the sides, "NAME" at the
    // centre; right-side positions mirrored) and its tube; returns the joints it added, in order.
    // A node without a joint belongs to the limb's previous joint (the parent for the first).
    std::vector<uint32_t> addLimb(uint32_t parent, const LimbShape& shape, BodySide side);

    uint32_t triangleCount() const { return static_cast<uint32_t>(indices_.size() / 3); }

    // The character: the mesh and every non-root joint lifted so that the lowest vertex is at
    // y = 0, rest poses the bind positions relative to the parents, inverse binds the inverses
    // of the global bind transforms. No animations yet; walk_speed 0.
    Character finish(std::string name, uint32_t color) const;

private:
    struct TubeSurface;
    // Appends stations [first, last] of `surface` as a fresh chart.
    void appendChart(const TubeSurface& surface, size_t first, size_t last);

    std::vector<Joint> joints_;
    std::vector<glm::vec3> positions_;  // parallel to joints_: the bind positions
    std::vector<Vertex> vertices_;
    std::vector<uint32_t> indices_;
    std::vector<SkinWeights> skin_;
    std::vector<uint32_t> chart_;
    uint32_t next_chart_ = 0;
};

// `position` mirrored to `side` (x negated on the right).
inline glm::vec3 onSide(glm::vec3 position, BodySide side)
{
    return side == BodySide::Right ? glm::vec3(-position.x, position.y, position.z) : position;
}

}  // namespace tessera
