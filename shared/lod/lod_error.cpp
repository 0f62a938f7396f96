#include "lod/lod_error.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <vector>

namespace tessera {

void measureLodErrors(std::span<const Vertex> vertices, std::span<const uint32_t> indices,
                      std::span<const uint32_t> collapse_to, std::span<LodStep> lod_steps)
{
    const size_t n = vertices.size();
    assert(collapse_to.size() == n && lod_steps.size() == n);
    if (n == 0) return;
    std::vector<uint8_t> referenced(n, 0);
    const size_t drawn = size_t(lod_steps[n - 1].triangles) * 3;
    for (size_t i = 0; i < drawn && i < indices.size(); ++i) referenced[indices[i]] = 1;

    // Vertex p follows its chain p = c0 > c1 > ...: for vNum in (c[k+1], c[k]] its image is
    // c[k+1]. Recording |p - c[k+1]| at vNum = c[k] and taking the maximum over every vNum at
    // or above gives the envelope (lod_error.h) without range updates.
    std::vector<double> at(n + 1, 0.0);
    for (size_t p = 0; p < n; ++p) {
        if (!referenced[p]) continue;
        const glm::dvec3 from(vertices[p].position);
        for (uint32_t c = uint32_t(p); collapse_to[c] != c;) {
            uint32_t next = collapse_to[c];
            at[c] = std::max(at[c], glm::length(from - glm::dvec3(vertices[next].position)));
            c = next;
        }
    }
    double envelope = 0.0;
    for (size_t vnum = n; vnum >= 1; --vnum) {
        envelope = std::max(envelope, at[vnum]);
        // Rounded up to a float, so that the stored value stays a bound.
        float stored = float(envelope);
        if (double(stored) < envelope) stored = std::nextafter(stored, INFINITY);
        lod_steps[vnum - 1].error = stored;
    }
}

}  // namespace tessera
