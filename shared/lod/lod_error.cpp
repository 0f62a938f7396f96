#include "lod/lod_error.h"

#include <algorithm>
#include <array>
#include <cassert>
#include <cmath>
#include <limits>
#include <vector>

#include "lod/equal_keys.h"
#include "lod/hausdorff.h"
#include "lod/triangle_tree.h"

namespace tessera {

namespace {

constexpr uint32_t kNone = std::numeric_limits<uint32_t>::max();

// At most this many triangles are searched for a moved point: keeps the replay's cost bounded
// where a collapse leaves a vertex of very high degree. With 32, the centre of a vessel's cap
// (a fan of 120 triangles) collapsing into its rim measured 3.5 units of error on a 7-unit
// cap that had not changed shape: most of the new fan was never looked at.
constexpr size_t kCandidates = 1024;
// A triangle whose longest edge is this many times the height onto it is a sliver (addSliverPoints).
constexpr float kSliverAspect = 4.0f;
// A distance below this share of the mesh's diagonal is not searched below (float rounding):
// a point that lies within it of its triangle keeps that triangle.
constexpr double kNegligible = 1e-5;
// Full-detail triangles tried for a changed triangle's point before the tree is asked.
constexpr size_t kNearbyOrigins = 8;

struct SamplePoint {
    glm::vec3 position;
    uint32_t origin;             // the full-detail triangle it lies on
    uint32_t triangle = kNone;   // the current triangle it is attached to (kNone: an orphan)
    float distance = 0.0f;       // to that triangle (an orphan: to its vertex)
};

class ErrorReplay {
public:
    ErrorReplay(std::span<const Vertex> vertices, std::span<const uint32_t> indices, uint32_t triangles)
        : vertices_(vertices), original_(indices.first(3 * size_t(triangles))), full_detail_({vertices, original_}),
          corners_(triangles), alive_(triangles, 1), incident_(vertices.size()), members_(triangles),
          orphans_(vertices.size()), reverse_(triangles, 0.0f), same_position_(samePositionRings(vertices))
    {
        Aabb box;
        for (const Vertex& v : vertices) box.extend(v.position);
        negligible_ = kNegligible * double(glm::length(box.size()));
        std::vector<uint8_t> sampled(vertices.size(), 0);
        for (uint32_t t = 0; t < triangles; ++t) {
            for (int k = 0; k < 3; ++k) corners_[t][k] = indices[3 * t + k];
            glm::vec3 centre(0.0f);
            for (uint32_t c : corners_[t]) {
                incident_[c].push_back(t);
                centre += vertices[c].position;
                if (!sampled[c]) {
                    sampled[c] = 1;
                    addPoint({vertices[c].position, t, t}, t);
                }
            }
            addPoint({centre / 3.0f, t, t}, t);
            for (int k = 0; k < 3; ++k)
                addPoint({(vertices[corners_[t][k]].position + vertices[corners_[t][(k + 1) % 3]].position) * 0.5f, t, t}, t);
            addSliverPoints(t);
        }
    }

    // Vertex v goes into u: returns the error after it, given the error `so_far` before.
    // Only the largest distance matters, so a point whose cheap bound (its old distance plus
    // how far its triangle's corner moved) stays within `so_far` is not measured again: on the
    // triangle that now holds it, it could not raise the error. A fraction of the cost.
    double collapse(uint32_t v, uint32_t u, double so_far)
    {
        moved_.clear();
        changed_.clear();
        for (uint32_t t : incident_[v]) {
            if (!alive_[t]) continue;
            moved_.insert(moved_.end(), members_[t].begin(), members_[t].end());
            members_[t].clear();
            for (uint32_t& c : corners_[t])
                if (c == v) c = u;
            const auto& k = corners_[t];
            if (k[0] == k[1] || k[1] == k[2] || k[0] == k[2]) {
                alive_[t] = 0;
            } else {
                incident_[u].push_back(t);
                changed_.push_back(t);
            }
        }
        std::vector<uint32_t>().swap(incident_[v]);
        moved_.insert(moved_.end(), orphans_[v].begin(), orphans_[v].end());
        std::vector<uint32_t>().swap(orphans_[v]);
        if (moved_.empty() && changed_.empty()) return so_far;

        // Where the moved points go: the triangles that replaced v's, else what is left around u's
        // position; that too for a point the first ones leave farther than the error so far.
        fan_of_u_.clear();
        bool fan_gathered = false;
        auto gatherFan = [&] {
            if (!fan_gathered) fanAtPosition(u, fan_of_u_), fan_gathered = true;
            return std::span<const uint32_t>(fan_of_u_).first(std::min<size_t>(fan_of_u_.size(), kCandidates));
        };
        const bool candidates_are_fan = changed_.empty();
        std::span<const uint32_t> candidates =
            candidates_are_fan ? gatherFan() : std::span<const uint32_t>(changed_).first(std::min<size_t>(changed_.size(), kCandidates));
        const float step = glm::length(vertices_[v].position - vertices_[u].position);
        double largest = so_far;
        // What a point may lie off without being looked at again: the error so far, but never
        // below negligible_, else every coplanar move (measured at 1e-14, not 0) searched them all.
        auto within = [&] { return std::max(largest, negligible_); };
        for (uint32_t p : moved_) {
            SamplePoint& point = points_[p];
            // No point of a triangle moved further than its corner did.
            uint32_t successor = point.triangle == kNone ? kNone : successorOf(point.triangle, u, candidates);
            if (successor == kNone && point.triangle != kNone && !alive_[point.triangle])
                successor = successorOf(point.triangle, u, gatherFan());
            float bound = point.distance + step;
            if (successor != kNone && double(bound) <= within()) {
                members_[successor].push_back(p);
                point.distance = bound;
                point.triangle = successor;
                continue;
            }
            float best = successor != kNone ? std::min(bound * bound, distance2(point.position, successor))
                                            : std::numeric_limits<float>::infinity();
            uint32_t best_triangle = successor;
            // Measured on its successor, it may still lie within the error so far: no need to
            // find the nearest of all the candidates.
            if (successor != kNone && double(best) <= within() * within()) {
                members_[successor].push_back(p);
                point.distance = std::sqrt(best);
                point.triangle = successor;
                continue;
            }
            nearestAmong(point.position, candidates, best, best_triangle);
            if (double(best) > within() * within() && !candidates_are_fan)
                nearestAmong(point.position, gatherFan(), best, best_triangle);
            best = std::sqrt(best);
            if (best_triangle == kNone) {
                // Its part of the mesh has shrunk to a point or an edge: measured to u and kept there.
                best = glm::length(point.position - vertices_[u].position);
                orphans_[u].push_back(p);
            } else {
                members_[best_triangle].push_back(p);
            }
            point.distance = best;
            point.triangle = best_triangle;
            largest = std::max(largest, double(best));
        }
        // The other way: a changed triangle's centre and edge midpoints against full detail.
        // They moved by at most half the step. A point within the error so far of the
        // triangle's own full-detail self, or of a few of those its points came from, cannot
        // raise it; only the others ask the tree over all of full detail.
        for (uint32_t t : changed_) {
            float bound = reverse_[t] + 0.5f * step;
            if (double(bound) <= within()) {
                reverse_[t] = bound;
                continue;
            }
            const glm::vec3 &a = position(t, 0), &b = position(t, 1), &c = position(t, 2);
            std::span<const uint32_t> members(members_[t]);
            members = members.first(std::min<size_t>(members.size(), kNearbyOrigins));
            const float within2 = float(within() * within());
            float worst = 0.0f;
            for (const glm::vec3& at : {(a + b + c) / 3.0f, (a + b) * 0.5f, (b + c) * 0.5f, (c + a) * 0.5f}) {
                uint32_t hint = t;
                float best = originDistance2(at, t);
                for (uint32_t p : members) {
                    float d = originDistance2(at, points_[p].origin);
                    if (d < best) best = d, hint = points_[p].origin;
                }
                if (best > within2) best = full_detail_.nearest2(at, hint);
                worst = std::max(worst, std::sqrt(best));
            }
            reverse_[t] = worst;
            largest = std::max(largest, double(worst));
        }
        return largest;
    }

private:
    // The triangle that now holds what `t` held: t itself if it survived the collapse, else
    // (it shrank to an edge) a live candidate with that edge's positions; kNone if there is none.
    uint32_t successorOf(uint32_t t, uint32_t u, std::span<const uint32_t> candidates) const
    {
        if (alive_[t]) return t;
        const auto& k = corners_[t];
        uint32_t w = k[0] != u ? k[0] : (k[1] != u ? k[1] : k[2]);
        if (w == u) return kNone;  // shrank to a point
        const glm::vec3 &at_u = vertices_[u].position, &at_w = vertices_[w].position;
        auto has = [&](const std::array<uint32_t, 3>& ck, const glm::vec3& at) {
            return vertices_[ck[0]].position == at || vertices_[ck[1]].position == at || vertices_[ck[2]].position == at;
        };
        for (uint32_t c : candidates)
            if (alive_[c] && has(corners_[c], at_u) && has(corners_[c], at_w)) return c;
        return kNone;
    }

    // The live triangles at u's position, whichever of its vertices (normals) they use: a box
    // corner's faces each have their own, and a point that leaves one face may lie on another.
    void fanAtPosition(uint32_t u, std::vector<uint32_t>& out)
    {
        uint32_t x = u;
        do {
            std::vector<uint32_t>& fan = incident_[x];
            fan.erase(std::remove_if(fan.begin(), fan.end(), [&](uint32_t t) { return !alive_[t]; }), fan.end());
            out.insert(out.end(), fan.begin(), fan.end());
            x = same_position_[x];
        } while (x != u);
        std::sort(out.begin(), out.end());
        out.erase(std::unique(out.begin(), out.end()), out.end());
    }

    // A sliver (a box's long side, a pipe's segment) gets points at the quarters of its edges
    // besides its centre and midpoints: with those few alone, a thin box folding flat moved
    // twice as far as they showed.
    void addSliverPoints(uint32_t t)
    {
        const glm::vec3* corner[3] = {&vertices_[corners_[t][0]].position, &vertices_[corners_[t][1]].position,
                                      &vertices_[corners_[t][2]].position};
        const glm::vec3 &a = *corner[0], &b = *corner[1], &c = *corner[2];
        float longest2 = std::max({glm::dot(b - a, b - a), glm::dot(c - b, c - b), glm::dot(a - c, a - c)});
        float twice_area = glm::length(glm::cross(b - a, c - a));
        if (!(longest2 > kSliverAspect * twice_area)) return;  // the longest edge against the height onto it
        for (int k = 0; k < 3; ++k)
            for (float at : {0.25f, 0.75f}) addPoint({glm::mix(*corner[k], *corner[(k + 1) % 3], at), t, t}, t);
    }

    // Lowers `best` (a squared distance) to p's nearest of `triangles`.
    void nearestAmong(const glm::vec3& p, std::span<const uint32_t> triangles, float& best, uint32_t& best_triangle) const
    {
        for (uint32_t t : triangles) {
            float d = distance2(p, t);
            if (d < best) best = d, best_triangle = t;
        }
    }

    void addPoint(const SamplePoint& point, uint32_t triangle)
    {
        members_[triangle].push_back(uint32_t(points_.size()));
        points_.push_back(point);
    }
    const glm::vec3& position(uint32_t t, int k) const { return vertices_[corners_[t][k]].position; }
    float distance2(const glm::vec3& p, uint32_t t) const
    {
        return distanceToTriangle2(p, position(t, 0), position(t, 1), position(t, 2));
    }
    float originDistance2(const glm::vec3& p, uint32_t t) const
    {
        const glm::vec3& a = vertices_[original_[3 * t]].position;
        const glm::vec3& b = vertices_[original_[3 * t + 1]].position;
        const glm::vec3& c = vertices_[original_[3 * t + 2]].position;
        return distanceToTriangle2(p, a, b, c);
    }

    std::span<const Vertex> vertices_;
    std::span<const uint32_t> original_;  // full detail's triangles
    TriangleTree full_detail_;            // over them
    std::vector<std::array<uint32_t, 3>> corners_;  // current corners of full detail's triangles
    std::vector<uint8_t> alive_;
    std::vector<std::vector<uint32_t>> incident_;   // per vertex: triangles with it as a corner (some dead)
    std::vector<SamplePoint> points_;
    std::vector<std::vector<uint32_t>> members_;    // per triangle: the points attached to it
    std::vector<std::vector<uint32_t>> orphans_;    // per vertex: points of parts shrunk into it
    std::vector<uint32_t> moved_, changed_, fan_of_u_;
    std::vector<float> reverse_;  // per triangle: its sample points' distance to full detail, or a bound of it
    std::vector<uint32_t> same_position_;
    double negligible_ = 0.0;  // kNegligible of the mesh's diagonal
};

}  // namespace

void measureLodErrors(std::span<const Vertex> vertices, std::span<const uint32_t> indices,
                      std::span<const uint32_t> collapse_to, std::span<LodStep> lod_steps)
{
    const size_t n = vertices.size();
    assert(collapse_to.size() == n && lod_steps.size() == n);
    if (n == 0) return;
    uint32_t triangles = std::min<uint32_t>(lod_steps[n - 1].triangles, uint32_t(indices.size() / 3));
    ErrorReplay replay(vertices, indices, triangles);
    double error = 0.0;
    lod_steps[n - 1].error = 0.0f;
    // Going from vNum = v + 1 to vNum = v removes vertex v.
    for (size_t v = n - 1; v >= 1; --v) {
        if (collapse_to[v] < v) error = replay.collapse(uint32_t(v), collapse_to[v], error);
        // Rounded up to a float, so that the stored value is never below the measured one.
        float stored = float(error);
        if (double(stored) < error) stored = std::nextafter(stored, INFINITY);
        lod_steps[v - 1].error = stored;
    }
}

}  // namespace tessera
