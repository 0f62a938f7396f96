// Half-edge collapse by quadric error.
//
// Garland & Heckbert, "Surface Simplification Using Quadric Error Metrics" (SIGGRAPH 1997):
// each point's quadric sums the planes of its triangles, plus planes through boundary edges
// perpendicular to their triangle (section 6.1), and a collapse costs the summed quadric of
// both ends at the kept end. Half-edge collapse (Hoppe, "Progressive Meshes", 1996) keeps the
// original positions, so every LOD is a prefix of the arrays. The classification of points
// into manifold/border/seam/locked follows meshoptimizer's simplifier.cpp (Kapoulkine).
// Ours where those are silent: one global priority queue with lazy invalidation instead of
// meshoptimizer's passes (we record one sequence, not one target); border and seam points may
// also collapse into locked points along their line; the seam's two vertices move in one
// collapse, their targets read off the two triangles of the seam edge. Corners (meshoptimizer
// locks them) collapse too where their faces allow: a corner's vertices on the edge's
// triangles go where those triangles say, and each other vertex into the target's vertex with
// the nearest normal, which must lie within 30 degrees or be opposite (shading is of the
// normal's line), so faceted surfaces simplify and a thin bar's back face folds onto its front,
// but a box's top never takes its side's normal. A closed part down to a tetrahedron folds flat
// and vanishes, and a boundary loop of three edges closes.

#include "lod/simplify_mesh.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <vector>

#include "lod/equal_keys.h"
#include "lod/lod_error.h"

namespace tessera {

namespace {

constexpr uint32_t kNone = ~0u;
// Boundary and seam planes weigh this much against the surface's own planes (both scale
// with length squared): enough to keep outlines, not so much that nothing else moves first.
constexpr double kBoundaryWeight = 10.0;
// A corner has at most this many vertices (normals) at its point: a box corner has three.
constexpr uint32_t kMaxWedges = 4;
// A corner's vertex may move onto one whose normal is this close (cos 30 degrees).
constexpr float kLikeNormal = 0.866f;
// A corner's vertex may also move onto one whose normal is opposite to its own within this
// (cos 1 degree): the renderer shades a normal's line, not its sign (shaders/mesh.frag.glsl),
// so a thin bar's back face may fold onto its front. Opposite normals interpolate along one
// line; nearly opposite ones would pass through every direction in between.
constexpr float kOppositeNormal = 0.99985f;
// A fold costs this many times the distance (its quadric this squared), so that a part's
// ordinary collapses come first: the selection draws a fold only once it is a tenth of a
// pixel wide (LodStep::fold), and a cheap fold early in the sequence would hold back every
// coarser LOD of the mesh until then.
constexpr double kFoldCostWeight = 8.0;

// Whether a vertex of normal a that takes normal b folds its faces onto the ones opposite.
bool isFold(const glm::vec3& a, const glm::vec3& b)
{
    return glm::dot(a, b) <= -kOppositeNormal;
}

// How alike two normals shade, for choosing a vertex's target: like normals first (nearest
// first), then opposite ones (a fold, which the selection holds back), both >= 0; anything
// else below 0. A like normal wins a tie with an opposite one: a double-sided sheet's point has
// both, and folding there would be for nothing.
float shadeLikeness(const glm::vec3& a, const glm::vec3& b)
{
    float d = glm::dot(a, b);
    if (d >= kLikeNormal) return 2.0f + d;
    if (d <= -kOppositeNormal) return 1.0f - d;
    return d - 2.0f;
}

// Corner: two or more normals, not a clean seam, on one boundary loop or none. Whether it is on
// a boundary is asked afresh (a loop of three edges may have closed); on one it collapses
// along the boundary, else along edges with two triangles.
enum class Kind : uint8_t { Manifold, Border, Seam, Corner, Locked };

struct Quadric {
    double a00 = 0, a01 = 0, a02 = 0, a11 = 0, a12 = 0, a22 = 0, b0 = 0, b1 = 0, b2 = 0, c = 0;

    void addPlane(const glm::dvec3& n, double d, double w)
    {
        a00 += w * n.x * n.x, a01 += w * n.x * n.y, a02 += w * n.x * n.z;
        a11 += w * n.y * n.y, a12 += w * n.y * n.z, a22 += w * n.z * n.z;
        b0 += w * n.x * d, b1 += w * n.y * d, b2 += w * n.z * d, c += w * d * d;
    }
    void add(const Quadric& q)
    {
        a00 += q.a00, a01 += q.a01, a02 += q.a02, a11 += q.a11, a12 += q.a12, a22 += q.a22;
        b0 += q.b0, b1 += q.b1, b2 += q.b2, c += q.c;
    }
    double error(const glm::dvec3& p) const
    {
        double e = p.x * (a00 * p.x + 2 * (a01 * p.y + a02 * p.z + b0)) + p.y * (a11 * p.y + 2 * (a12 * p.z + b1)) +
                   p.z * (a22 * p.z + 2 * b2) + c;
        return e > 0 ? e : 0;
    }
};

struct Candidate {
    uint32_t target;
    uint32_t edge_triangles;  // triangles on the edge to target
    uint32_t opposite[2];     // their third points
    uint32_t from[kMaxWedges], to[kMaxWedges];  // wedge map: vertex of this point -> vertex of the target
    uint32_t mapped;
    bool consistent;
    double cost;
};

struct QueueEntry {
    float cost;
    uint32_t point;
    uint32_t version;
    bool operator<(const QueueEntry& o) const  // max-heap order: cheapest on top
    {
        return cost != o.cost ? cost > o.cost : point > o.point;
    }
};

class Simplifier {
public:
    Simplifier(std::span<const Vertex> vertices, std::span<const uint32_t> indices, std::span<const uint32_t> keys);
    void run();

    // Results, in original numbering.
    std::vector<uint32_t> order;          // collapsed vertices, first collapsed first
    std::vector<uint32_t> into;           // per vertex: what it collapsed into (kNone: kept)
    std::vector<uint32_t> death;          // per triangle: the vertex whose collapse removes it
    std::vector<uint8_t> input_degenerate;  // per triangle
    std::vector<uint8_t> wedge;           // per vertex: takes part in the simplification
    std::vector<uint32_t> canonical;      // per vertex: the first vertex with its position and normal
    std::vector<float> fold;              // per vertex: how far it moved onto the opposite normal (0: it did not)

private:
    uint32_t point(uint32_t corner) const { return tp_[corner]; }
    void classify();
    void gatherCorners(uint32_t p, std::vector<uint32_t>& out);
    static void gatherWedges(std::span<const uint32_t> corners, std::span<const uint32_t> tw, std::vector<uint32_t>& out);
    void mapRemainingWedges(uint32_t p, Candidate& c);
    bool best(uint32_t p, bool validate, Candidate& result);
    bool flips(uint32_t p, const Candidate& c) const;
    bool linkBroken(uint32_t p, const Candidate& c) const;
    bool closesTriangularHole(const Candidate& c, uint32_t y) const;
    bool foldsAway(uint32_t p, const Candidate& c) const;
    bool facesFindLikeNormals(uint32_t p, const Candidate& c, bool& folds);
    // The target's vertex (target_wedges_) that shades most like v, among those of v's
    // attribute key when there are keys and one has it (else among all).
    uint32_t nearestShade(uint32_t v) const;
    bool keyOnTarget(uint32_t v) const;  // whether a target vertex has v's key (always without keys)
    void evaluate(uint32_t p);
    void collapse(uint32_t p, Candidate c);

    std::span<const Vertex> vertices_;
    std::span<const uint32_t> keys_;   // per vertex, or empty
    uint32_t n_ = 0, m_ = 0;
    std::vector<uint32_t> pos_of_;     // per vertex: the first vertex at its position ("point")
    std::vector<uint32_t> tw_;         // per corner: current vertex (exact duplicates merged)
    std::vector<uint32_t> tp_;         // per corner: its point, pos_of_[tw_] kept at hand
    std::vector<uint32_t> head_, next_;  // per point / per corner: lists of the corners at a point
    std::vector<uint8_t> dead_;        // per triangle
    std::vector<glm::dvec3> position_; // per point, relative to the mesh's centre
    std::vector<Quadric> quadric_;     // per point
    std::vector<double> self_error_;   // per point: its quadric at itself, what collapsing into it adds
    std::vector<Kind> kind_;           // per point
    std::vector<uint8_t> alive_;       // per point
    std::vector<uint8_t> wedges_;      // per point: how many vertices (distinct normals) it has
    std::vector<uint32_t> version_;    // per point
    std::vector<uint32_t> best_target_;  // per point: where its queued entry collapses it
    std::vector<float> queued_cost_;     // per point: at what cost
    std::vector<uint32_t> mark_, slot_;  // per point: scratch for neighbour sets
    uint32_t stamp_ = 0;
    std::vector<uint32_t> corners_, other_corners_, ring_, neighbours_, wedge_list_, target_wedges_;
    std::vector<Candidate> candidates_;
    std::vector<QueueEntry> queue_;
};

Simplifier::Simplifier(std::span<const Vertex> vertices, std::span<const uint32_t> indices, std::span<const uint32_t> keys)
    : vertices_(vertices), keys_(keys), n_(uint32_t(vertices.size())), m_(uint32_t(indices.size() / 3))
{
    pos_of_ = firstOfEqualPosition(vertices);
    canonical = firstOfEqual<7>(n_, [&](uint32_t v, uint32_t* w) {
        for (int i = 0; i < 3; ++i) w[i] = floatKey(vertices[v].position[i]), w[3 + i] = floatKey(vertices[v].normal[i]);
        w[6] = keys.empty() ? 0 : keys[v];
    });
    tw_.resize(size_t(m_) * 3);
    tp_.resize(size_t(m_) * 3);
    dead_.assign(m_, 0);
    input_degenerate.assign(m_, 0);
    death.assign(m_, kNone);
    wedge.assign(n_, 0);
    into.assign(n_, kNone);
    fold.assign(n_, 0.0f);
    for (uint32_t t = 0; t < m_; ++t) {
        for (int k = 0; k < 3; ++k) {
            assert(indices[3 * t + k] < n_);
            tw_[3 * t + k] = canonical[indices[3 * t + k]];
            tp_[3 * t + k] = pos_of_[tw_[3 * t + k]];
        }
        uint32_t a = point(3 * t), b = point(3 * t + 1), c = point(3 * t + 2);
        if (a == b || b == c || a == c) {
            input_degenerate[t] = dead_[t] = 1;
            continue;
        }
        for (int k = 0; k < 3; ++k) wedge[tw_[3 * t + k]] = 1;
    }

    Aabb box;
    for (const Vertex& v : vertices) box.extend(v.position);
    glm::dvec3 centre = n_ ? glm::dvec3(box.center()) : glm::dvec3(0.0);
    position_.resize(n_);
    for (uint32_t v = 0; v < n_; ++v) position_[v] = glm::dvec3(vertices[v].position) - centre;

    head_.assign(n_, kNone);
    next_.assign(size_t(m_) * 3, kNone);
    for (uint32_t t = m_; t-- > 0;)
        if (!dead_[t])
            for (uint32_t c = 3 * t + 3; c-- > 3 * t;) next_[c] = head_[point(c)], head_[point(c)] = c;

    kind_.assign(n_, Kind::Locked);
    alive_.assign(n_, 0);
    wedges_.assign(n_, 0);
    for (uint32_t v = 0; v < n_; ++v)
        if (wedge[v]) {
            alive_[pos_of_[v]] = 1;
            if (wedges_[pos_of_[v]] < 255) ++wedges_[pos_of_[v]];
        }
    quadric_.assign(n_, Quadric{});
    version_.assign(n_, 0);
    best_target_.assign(n_, kNone);
    queued_cost_.assign(n_, 0.0f);
    mark_.assign(n_, 0);
    slot_.assign(n_, 0);
    classify();
    self_error_.resize(n_);
    for (uint32_t v = 0; v < n_; ++v) self_error_[v] = quadric_[v].error(position_[v]);
}

// Finds boundary, seam and non-manifold edges through a table of position-space edges, adds
// the quadrics, and classifies every point.
void Simplifier::classify()
{
    struct Edge {
        uint64_t key = ~uint64_t(0);
        uint32_t corner[2];  // the half-edges' first corners (corner -> next corner in its triangle)
        uint32_t count = 0;
    };
    std::vector<Edge> edges(tableSize(size_t(m_) * 3));
    size_t mask = edges.size() - 1;
    auto nextCorner = [](uint32_t c) { return c % 3 == 2 ? c - 2 : c + 1; };
    for (uint32_t c = 0; c < 3 * m_; ++c) {
        if (dead_[c / 3]) continue;
        uint32_t a = point(c), b = point(nextCorner(c));
        uint64_t key = uint64_t(std::min(a, b)) << 32 | std::max(a, b);
        uint32_t words[2] = {uint32_t(key >> 32), uint32_t(key)};
        for (size_t s = mixHash(words, 2) & mask;; s = (s + 1) & mask) {
            if (edges[s].count == 0) edges[s].key = key;
            if (edges[s].key != key) continue;
            if (edges[s].count < 2) edges[s].corner[edges[s].count] = c;
            ++edges[s].count;
            break;
        }
    }

    std::vector<uint8_t> broken(n_, 0);  // touches a non-manifold edge
    std::vector<uint8_t> bnd_in(n_, 0), bnd_out(n_, 0), open_in(n_, 0), open_out(n_, 0);
    auto bump = [](uint8_t& x) { x = uint8_t(x < 255 ? x + 1 : x); };
    auto edgePlane = [&](uint32_t c, double weight) {
        uint32_t t = c / 3, a = point(c), b = point(nextCorner(c));
        glm::dvec3 p0 = position_[point(3 * t)], p1 = position_[point(3 * t + 1)], p2 = position_[point(3 * t + 2)];
        glm::dvec3 normal = glm::cross(p1 - p0, p2 - p0), e = position_[b] - position_[a];
        double len2 = glm::dot(e, e), nlen = glm::length(normal);
        if (len2 == 0 || nlen == 0) return;
        glm::dvec3 n = glm::normalize(glm::cross(e, normal / nlen));
        double d = -glm::dot(n, position_[a]), w = weight * kBoundaryWeight * len2;
        quadric_[a].addPlane(n, d, w);
        quadric_[b].addPlane(n, d, w);
    };
    for (const Edge& e : edges) {
        if (e.count == 0) continue;
        uint32_t c0 = e.corner[0], a = point(c0), b = point(nextCorner(c0));
        if (e.count == 1) {
            bump(bnd_out[a]), bump(bnd_in[b]);
            bump(open_out[tw_[c0]]), bump(open_in[tw_[nextCorner(c0)]]);
            edgePlane(c0, 1.0);
            continue;
        }
        uint32_t c1 = e.corner[1];
        if (e.count > 2 || point(c1) != b) {
            broken[a] = broken[b] = 1;
            continue;
        }
        if (tw_[c0] != tw_[nextCorner(c1)] || tw_[nextCorner(c0)] != tw_[c1]) {  // seam: sides differ in normals
            bump(open_out[tw_[c0]]), bump(open_in[tw_[nextCorner(c0)]]);
            bump(open_out[tw_[c1]]), bump(open_in[tw_[nextCorner(c1)]]);
            edgePlane(c0, 0.5);
            edgePlane(c1, 0.5);
        }
    }

    for (uint32_t t = 0; t < m_; ++t) {
        if (dead_[t]) continue;
        uint32_t a = point(3 * t), b = point(3 * t + 1), c = point(3 * t + 2);
        glm::dvec3 normal = glm::cross(position_[b] - position_[a], position_[c] - position_[a]);
        double len = glm::length(normal);
        if (len == 0) continue;
        glm::dvec3 n = normal / len;
        double d = -glm::dot(n, position_[a]), area = 0.5 * len;
        for (uint32_t p : {a, b, c}) quadric_[p].addPlane(n, d, area);
    }

    std::vector<uint8_t> clean_seam(n_, 1);  // per point: each of its vertices on one seam line
    for (uint32_t v = 0; v < n_; ++v)
        if (wedge[v] && (open_in[v] != 1 || open_out[v] != 1)) clean_seam[pos_of_[v]] = 0;
    for (uint32_t v = 0; v < n_; ++v) {
        if (!wedge[v] || pos_of_[v] != v) continue;
        Kind kind = Kind::Locked;
        if (broken[v]) {
        } else if (wedges_[v] == 1) {
            if (bnd_in[v] == 0 && bnd_out[v] == 0) kind = Kind::Manifold;
            else if (bnd_in[v] == 1 && bnd_out[v] == 1) kind = Kind::Border;
        } else if (wedges_[v] == 2 && bnd_in[v] == 0 && bnd_out[v] == 0 && clean_seam[v]) {
            kind = Kind::Seam;
        } else if (wedges_[v] <= kMaxWedges && bnd_in[v] == bnd_out[v] && bnd_in[v] <= 1) {
            kind = Kind::Corner;
        }
        kind_[v] = kind;
    }
}

// The live corners at point p, dropping dead ones from its list on the way.
void Simplifier::gatherCorners(uint32_t p, std::vector<uint32_t>& out)
{
    out.clear();
    uint32_t* link = &head_[p];
    while (*link != kNone) {
        uint32_t c = *link;
        if (dead_[c / 3]) {
            *link = next_[c];
            continue;
        }
        out.push_back(c);
        link = &next_[c];
    }
}

// The cheapest collapse of point p, if any; with `validate`, the cheapest that flips no
// triangle and either folds a closed part away or keeps the link condition and gives every
// corner vertex a like normal (dearer: it walks the target's triangles too).
bool Simplifier::best(uint32_t p, bool validate, Candidate& result)
{
    if (!alive_[p] || kind_[p] == Kind::Locked) return false;
    gatherCorners(p, corners_);
    ++stamp_;
    candidates_.clear();
    auto edgeTriangle = [&](uint32_t x, uint32_t opposite, uint32_t from, uint32_t to) {
        if (mark_[x] != stamp_) {
            mark_[x] = stamp_;
            slot_[x] = uint32_t(candidates_.size());
            candidates_.push_back(Candidate{x, 0, {kNone, kNone}, {kNone, kNone}, {kNone, kNone}, 0, true, 0.0});
        }
        Candidate& c = candidates_[slot_[x]];
        if (c.edge_triangles < 2) c.opposite[c.edge_triangles] = opposite;
        ++c.edge_triangles;
        for (uint32_t i = 0; i < c.mapped; ++i)
            if (c.from[i] == from) {
                c.consistent &= c.to[i] == to;
                return;
            }
        if (c.mapped == kMaxWedges) c.consistent = false;
        else c.from[c.mapped] = from, c.to[c.mapped] = to, ++c.mapped;
    };
    for (uint32_t corner : corners_) {
        uint32_t t = corner / 3, k = corner % 3;
        uint32_t c1 = 3 * t + (k + 1) % 3, c2 = 3 * t + (k + 2) % 3;
        edgeTriangle(point(c1), point(c2), tw_[corner], tw_[c1]);
        edgeTriangle(point(c2), point(c1), tw_[corner], tw_[c2]);
    }

    // A corner's vertices are those of its live triangles (collapses may have emptied some); the
    // edge's triangles need not reach them all (mapRemainingWedges).
    bool corner = kind_[p] == Kind::Corner, along_border = kind_[p] == Kind::Border;
    if (corner) {
        gatherWedges(corners_, tw_, wedge_list_);
        if (wedge_list_.size() > kMaxWedges) return false;
        size_t boundary_edges = 0;
        for (const Candidate& c : candidates_) boundary_edges += c.edge_triangles == 1;
        if (boundary_edges != 0 && boundary_edges != 2) return false;  // not one boundary loop (or not yet)
        along_border = boundary_edges == 2;
    }
    size_t valid = 0;
    for (Candidate& c : candidates_) {
        bool ok = c.consistent && c.edge_triangles <= 2 && (corner ? c.mapped >= 1 : c.mapped == wedges_[p]);
        ok &= along_border ? c.edge_triangles == 1 : c.edge_triangles == 2;
        if (!ok) continue;
        const glm::dvec3& q = position_[c.target];
        c.cost = quadric_[p].error(q) + self_error_[c.target];
        candidates_[valid++] = c;
    }
    candidates_.resize(valid);
    if (!validate) {
        if (valid == 0) return false;
        result = *std::min_element(candidates_.begin(), candidates_.end(), [](const Candidate& a, const Candidate& b) {
            return a.cost != b.cost ? a.cost < b.cost : a.target < b.target;
        });
        return true;
    }
    std::sort(candidates_.begin(), candidates_.end(), [](const Candidate& a, const Candidate& b) {
        return a.cost != b.cost ? a.cost < b.cost : a.target < b.target;
    });
    // A fold's cost is raised (kFoldCostWeight), so the cheapest valid one is searched for: the
    // list is sorted by the costs before that, which only grow.
    bool found = false;
    for (const Candidate& c : candidates_) {
        if (found && c.cost >= result.cost) break;
        if (flips(p, c)) continue;
        gatherCorners(c.target, other_corners_);  // for the three checks below
        bool folds = false;
        if (foldsAway(p, c) || (!linkBroken(p, c) && facesFindLikeNormals(p, c, folds))) {
            double cost = folds ? c.cost * kFoldCostWeight * kFoldCostWeight : c.cost;
            if (!found || cost < result.cost) {
                result = c;
                result.cost = cost;
                found = true;
            }
        }
    }
    return found;
}

// Whether moving p onto the target turns one of p's remaining triangles over (or flat).
bool Simplifier::flips(uint32_t p, const Candidate& c) const
{
    const glm::dvec3 &from = position_[p], &to = position_[c.target];
    for (uint32_t corner : corners_) {
        uint32_t t = corner / 3, k = corner % 3;
        uint32_t b = point(3 * t + (k + 1) % 3), d = point(3 * t + (k + 2) % 3);
        if (b == c.target || d == c.target) continue;
        const glm::dvec3 &pb = position_[b], &pd = position_[d];
        if (glm::dot(glm::cross(pb - from, pd - from), glm::cross(pb - to, pd - to)) <= 0) return true;
    }
    return false;
}

// The link condition (Dey et al.): p and the target may share no neighbour but the third
// points of the edge's triangles, or the collapse pinches the surface. Also refuses to fold a
// surface flat where p's triangle through both third points would land on the target's
// (foldsAway allows that where nothing else is left of the part). other_corners_ holds the
// target's corners.
bool Simplifier::linkBroken(uint32_t p, const Candidate& c) const
{
    if (c.edge_triangles == 2)
        for (uint32_t corner : corners_) {
            uint32_t t = corner / 3;
            uint32_t a = point(3 * t), b = point(3 * t + 1), d = point(3 * t + 2);
            bool has0 = a == c.opposite[0] || b == c.opposite[0] || d == c.opposite[0];
            bool has1 = a == c.opposite[1] || b == c.opposite[1] || d == c.opposite[1];
            if (has0 && has1) return true;
        }
    for (uint32_t corner : other_corners_) {
        uint32_t t = corner / 3;
        for (uint32_t i = 0; i < 3; ++i) {
            uint32_t y = point(3 * t + i);
            if (y == c.target || y == p || mark_[y] != stamp_) continue;
            if (y != c.opposite[0] && y != c.opposite[1] && !closesTriangularHole(c, y)) return true;
        }
    }
    return false;
}

// Whether the collapse folds what is left of a closed part flat: a tetrahedron into the two
// sides of a triangle, those into nothing. That is how a small closed part leaves, at an error
// the replay measures. other_corners_ holds the target's corners.
bool Simplifier::foldsAway(uint32_t p, const Candidate& c) const
{
    auto withinEdgeTriangles = [&](std::span<const uint32_t> corners) {
        for (uint32_t corner : corners)
            for (uint32_t i = 0; i < 3; ++i) {
                uint32_t y = point(3 * (corner / 3) + i);
                if (y != p && y != c.target && y != c.opposite[0] && y != c.opposite[1]) return false;
            }
        return true;
    };
    return c.edge_triangles == 2 && withinEdgeTriangles(corners_) && withinEdgeTriangles(other_corners_);
}

// Whether every vertex of corner p that the edge's triangles do not map finds one at the
// target that shades alike (shadeLikeness), and into `folds` whether one of them takes the
// opposite normal. Else the faces of that vertex would be shaded with a normal from another
// face: a pad's top corner sliding down onto its side's normal would shade the whole top as
// a wall. wedge_list_ holds p's vertices (best), other_corners_ the target's corners.
bool Simplifier::facesFindLikeNormals(uint32_t p, const Candidate& c, bool& folds)
{
    folds = false;
    if (kind_[p] != Kind::Corner) return true;
    gatherWedges(other_corners_, tw_, target_wedges_);
    for (uint32_t v : wedge_list_) {
        if (std::find(c.from, c.from + c.mapped, v) != c.from + c.mapped) continue;
        if (!keyOnTarget(v)) return false;  // it would cross an attribute seam
        uint32_t w = nearestShade(v);
        if (shadeLikeness(vertices_[v].normal, vertices_[w].normal) < 0.0f) return false;
        folds |= isFold(vertices_[v].normal, vertices_[w].normal);
    }
    return true;
}

bool Simplifier::keyOnTarget(uint32_t v) const
{
    if (keys_.empty()) return true;
    return std::any_of(target_wedges_.begin(), target_wedges_.end(), [&](uint32_t w) { return keys_[w] == keys_[v]; });
}

uint32_t Simplifier::nearestShade(uint32_t v) const
{
    uint32_t nearest = target_wedges_.front();
    float nearness = -4.0f;
    const bool same_key_only = !keys_.empty() && keyOnTarget(v);
    for (uint32_t w : target_wedges_) {
        if (same_key_only && keys_[w] != keys_[v]) continue;
        float d = shadeLikeness(vertices_[v].normal, vertices_[w].normal);
        if (d > nearness) nearest = w, nearness = d;
    }
    return nearest;
}

// Whether p, the target and y are a boundary loop of three edges, which a collapse along one
// of them closes (two triangles then meet at the target-y edge): a tube's open end once its
// ring is down to three points. corners_ and other_corners_ hold p's and the target's corners.
bool Simplifier::closesTriangularHole(const Candidate& c, uint32_t y) const
{
    if (c.edge_triangles != 1) return false;
    auto trianglesWith = [&](std::span<const uint32_t> corners) {
        uint32_t count = 0;
        for (uint32_t corner : corners) {
            uint32_t t = corner / 3;
            count += point(3 * t) == y || point(3 * t + 1) == y || point(3 * t + 2) == y;
        }
        return count;
    };
    return trianglesWith(corners_) == 1 && trianglesWith(other_corners_) == 1;
}

void Simplifier::evaluate(uint32_t p)
{
    Candidate c;
    bool found = best(p, false, c);
    if (found && c.target == best_target_[p] && float(c.cost) == queued_cost_[p]) return;  // its entry stands
    ++version_[p];
    best_target_[p] = found ? c.target : kNone;
    if (!found) return;
    queued_cost_[p] = float(c.cost);
    queue_.push_back(QueueEntry{float(c.cost), p, version_[p]});
    std::push_heap(queue_.begin(), queue_.end());
}

// The distinct vertices of `corners`, in ascending order.
void Simplifier::gatherWedges(std::span<const uint32_t> corners, std::span<const uint32_t> tw, std::vector<uint32_t>& out)
{
    out.clear();
    for (uint32_t corner : corners) out.push_back(tw[corner]);
    std::sort(out.begin(), out.end());
    out.erase(std::unique(out.begin(), out.end()), out.end());
}

// Gives each vertex of corner p that the edge's triangles did not map the target's vertex
// that shades most like it (nearestShade); the lowest-numbered of equals.
void Simplifier::mapRemainingWedges(uint32_t p, Candidate& c)
{
    gatherCorners(p, corners_);
    gatherWedges(corners_, tw_, wedge_list_);
    gatherCorners(c.target, other_corners_);
    gatherWedges(other_corners_, tw_, target_wedges_);
    for (uint32_t v : wedge_list_) {
        if (std::find(c.from, c.from + c.mapped, v) != c.from + c.mapped) continue;
        assert(c.mapped < kMaxWedges);
        c.from[c.mapped] = v, c.to[c.mapped] = nearestShade(v), ++c.mapped;
    }
}

void Simplifier::collapse(uint32_t p, Candidate c)
{
    if (kind_[p] == Kind::Corner) mapRemainingWedges(p, c);
    // The point's vertices leave in ascending order, so the sequence depends on the numbering
    // only (insertion sort: at most kMaxWedges of them).
    for (uint32_t i = 1; i < c.mapped; ++i)
        for (uint32_t j = i; j > 0 && c.from[j] < c.from[j - 1]; --j) {
            std::swap(c.from[j], c.from[j - 1]);
            std::swap(c.to[j], c.to[j - 1]);
        }
    bool folds = false;
    for (uint32_t i = 0; i < c.mapped; ++i) folds |= isFold(vertices_[c.from[i]].normal, vertices_[c.to[i]].normal);
    const float moved = folds ? float(glm::length(position_[p] - position_[c.target])) : 0.0f;
    for (uint32_t i = 0; i < c.mapped; ++i) {
        into[c.from[i]] = c.to[i];
        fold[c.from[i]] = moved;
        order.push_back(c.from[i]);
    }
    auto mapped = [&](uint32_t v) {
        for (uint32_t i = 0; i < c.mapped; ++i)
            if (c.from[i] == v) return c.to[i];
        assert(false && "a vertex of the point left unmapped");
        return v;
    };
    ++stamp_;
    neighbours_.clear();
    auto touched = [&](uint32_t y) {
        if (y != c.target && mark_[y] != stamp_) mark_[y] = stamp_, neighbours_.push_back(y);
    };
    for (uint32_t corner = head_[p]; corner != kNone;) {
        uint32_t following = next_[corner], t = corner / 3, k = corner % 3;
        if (!dead_[t]) {
            uint32_t b = point(3 * t + (k + 1) % 3), d = point(3 * t + (k + 2) % 3);
            touched(b), touched(d);
            if (b == c.target || d == c.target) {
                dead_[t] = 1;
                death[t] = tw_[corner];
            } else {
                tw_[corner] = mapped(tw_[corner]);
                tp_[corner] = c.target;
                next_[corner] = head_[c.target];
                head_[c.target] = corner;
            }
        }
        corner = following;
    }
    head_[p] = kNone;
    alive_[p] = 0;
    ++version_[p];
    quadric_[c.target].add(quadric_[p]);
    self_error_[c.target] = quadric_[c.target].error(position_[c.target]);

    // Who needs a new cost: p's neighbours (their triangles changed) and the target's
    // neighbours that meant to collapse into it (it got dearer). The target's other neighbours
    // keep their choice: only costs into the target grew.
    gatherCorners(c.target, ring_);
    for (uint32_t corner : ring_) {
        uint32_t t = corner / 3;
        for (uint32_t j = 0; j < 3; ++j) {
            uint32_t y = point(3 * t + j);
            if (best_target_[y] == c.target) touched(y);
        }
    }
    for (uint32_t y : neighbours_) evaluate(y);
    evaluate(c.target);
}

void Simplifier::run()
{
    for (uint32_t p = 0; p < n_; ++p)
        if (alive_[p] && pos_of_[p] == p) evaluate(p);
    while (!queue_.empty()) {
        std::pop_heap(queue_.begin(), queue_.end());
        QueueEntry entry = queue_.back();
        queue_.pop_back();
        if (!alive_[entry.point] || entry.version != version_[entry.point]) continue;
        // Queued costs skip the validity checks (most collapses that are cheapest are valid); here
        // the cheapest valid one must still cost what was queued, or p goes back in line.
        Candidate c;
        if (!best(entry.point, true, c)) {
            ++version_[entry.point];
            best_target_[entry.point] = kNone;
            continue;
        }
        if (float(c.cost) > entry.cost) {
            ++version_[entry.point];
            best_target_[entry.point] = c.target;
            queued_cost_[entry.point] = float(c.cost);
            queue_.push_back(QueueEntry{float(c.cost), entry.point, version_[entry.point]});
            std::push_heap(queue_.begin(), queue_.end());
            continue;
        }
        collapse(entry.point, c);
    }
}

}  // namespace

uint32_t simplifyMesh(std::span<Vertex> vertices, std::span<uint32_t> indices, std::span<uint32_t> collapse_to,
                      std::span<LodStep> lod_steps, std::span<const uint32_t> attribute_keys,
                      std::span<uint32_t> original_vertex)
{
    assert(indices.size() % 3 == 0 && collapse_to.size() == vertices.size() && lod_steps.size() == vertices.size());
    assert(attribute_keys.empty() || attribute_keys.size() == vertices.size());
    assert(original_vertex.empty() || original_vertex.size() == vertices.size());
    uint32_t n = uint32_t(vertices.size()), m = uint32_t(indices.size() / 3);
    if (n == 0) return 0;
    Simplifier s(vertices, indices, attribute_keys);
    s.run();

    // Collapse sequence over all vertices: unreferenced ones, then exact duplicates, then the
    // simplification's; the kept ones are the coarsest mesh.
    std::vector<uint8_t> used(n, 0);
    for (uint32_t t = 0; t < m; ++t)
        if (!s.input_degenerate[t])
            for (int k = 0; k < 3; ++k) used[indices[3 * t + k]] = 1;
    std::vector<uint32_t> sequence, target(n, kNone), kept;
    for (uint32_t v = 0; v < n; ++v)
        if (!used[v] && !s.wedge[v]) sequence.push_back(v);
    for (uint32_t v = 0; v < n; ++v)
        if (used[v] && !s.wedge[v]) sequence.push_back(v);
    for (uint32_t v = 0; v < n; ++v)
        if (s.wedge[v] && s.into[v] == kNone) kept.push_back(v);
    if (kept.empty()) {  // nothing drawable: keep one vertex, the LOD is empty
        kept.push_back(sequence.front());
        sequence.erase(sequence.begin());
    }
    sequence.insert(sequence.end(), s.order.begin(), s.order.end());
    assert(kept.size() + sequence.size() == n);

    std::vector<uint32_t> new_index(n);
    for (uint32_t i = 0; i < kept.size(); ++i) new_index[kept[i]] = i;
    for (uint32_t i = 0; i < sequence.size(); ++i) new_index[sequence[i]] = n - 1 - i;
    uint32_t min_vertex_count = uint32_t(kept.size());

    // Triangles by the vNum at which they vanish: key = 1 + the index of the vertex whose
    // collapse removes them (0: in the coarsest mesh), counting sort, stable.
    std::vector<uint32_t> first_of_key(size_t(n) + 2, 0);
    auto keyOf = [&](uint32_t t) { return s.death[t] == kNone ? 0 : new_index[s.death[t]] + 1; };
    for (uint32_t t = 0; t < m; ++t)
        if (!s.input_degenerate[t]) ++first_of_key[keyOf(t) + 1];
    for (size_t k = 1; k < first_of_key.size(); ++k) first_of_key[k] += first_of_key[k - 1];
    std::vector<uint32_t> cursor(first_of_key.begin(), first_of_key.end() - 1);
    std::vector<uint32_t> triangle_order(m);
    uint32_t tail = first_of_key[n + 1];
    for (uint32_t t = 0; t < m; ++t) triangle_order[s.input_degenerate[t] ? tail++ : cursor[keyOf(t)]++] = t;

    std::vector<uint32_t> old_indices(indices.begin(), indices.end());
    for (uint32_t i = 0; i < m; ++i)
        for (int k = 0; k < 3; ++k) indices[3 * i + k] = new_index[old_indices[3 * triangle_order[i] + k]];
    std::vector<Vertex> old_vertices(vertices.begin(), vertices.end());
    for (uint32_t v = 0; v < n; ++v) vertices[new_index[v]] = old_vertices[v];
    if (!original_vertex.empty())
        for (uint32_t v = 0; v < n; ++v) original_vertex[new_index[v]] = v;

    for (uint32_t v = 0; v < n; ++v) {
        uint32_t to = s.into[v];                     // collapsed by the simplification
        if (s.wedge[v] && to == kNone) to = v;       // kept
        if (!s.wedge[v] && used[v]) to = s.canonical[v];  // an exact duplicate: into its first copy
        collapse_to[new_index[v]] = to == kNone ? 0 : new_index[to];  // unreferenced: anywhere below
    }

    uint32_t referenced = 0, alive = 0;
    for (uint32_t vnum = 1; vnum <= n; ++vnum) {
        uint32_t count = first_of_key[std::max(vnum, min_vertex_count) + 1];
        for (; alive < count; ++alive)
            for (int k = 0; k < 3; ++k) referenced = std::max(referenced, indices[3 * alive + k] + 1);
        lod_steps[vnum - 1] = LodStep{count, referenced};
    }
    measureLodErrors(vertices, indices, collapse_to, lod_steps);
    // Each step's fold: the largest move onto the opposite normal of a vertex it has collapsed.
    std::vector<float> fold_at(n, 0.0f);
    for (uint32_t v = 0; v < n; ++v) fold_at[new_index[v]] = s.fold[v];
    float fold = 0.0f;
    for (uint32_t v = n; v-- > 0;) {
        lod_steps[v].fold = fold;  // vNum = v + 1: the vertices from v + 1 up have collapsed
        fold = std::max(fold, fold_at[v]);
    }
    return min_vertex_count;
}

}  // namespace tessera
