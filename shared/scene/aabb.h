#pragma once
// Axis-aligned bounding box; an empty box has min > max.

#include <cmath>
#include <limits>

#include <glm/glm.hpp>

namespace tessera {

struct Aabb {
    glm::vec3 min{std::numeric_limits<float>::max()};
    glm::vec3 max{-std::numeric_limits<float>::max()};

    bool empty() const { return min.x > max.x || min.y > max.y || min.z > max.z; }
    void extend(const glm::vec3& p)
    {
        min = glm::min(min, p);
        max = glm::max(max, p);
    }
    void extend(const Aabb& b)
    {
        if (b.empty()) return;
        min = glm::min(min, b.min);
        max = glm::max(max, b.max);
    }
    glm::vec3 center() const { return (min + max) * 0.5f; }
    glm::vec3 size() const { return empty() ? glm::vec3(0.0f) : max - min; }
    float diagonal() const { return glm::length(size()); }
};

// The box around the eight corners of `box` transformed by the affine matrix `m`.
inline Aabb transformAabb(const glm::mat4& m, const Aabb& box)
{
    if (box.empty()) return box;
    // Arvo's method: per row, pick the min/max contribution of each axis.
    Aabb out;
    glm::vec3 t(m[3]);
    out.min = out.max = t;
    for (int col = 0; col < 3; ++col) {
        for (int row = 0; row < 3; ++row) {
            float a = m[col][row] * box.min[col];
            float b = m[col][row] * box.max[col];
            out.min[row] += std::min(a, b);
            out.max[row] += std::max(a, b);
        }
    }
    return out;
}

}  // namespace tessera
