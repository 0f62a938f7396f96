#include "scene/ground.h"

#include <algorithm>
#include <cmath>

#include <glm/gtc/matrix_transform.hpp>

namespace tessera {

Scene makeGround(float size)
{
    Scene scene;
    // One tile, 4 x 4 quads, so that its LOD has something to collapse and its depth interpolates well.
    constexpr uint32_t kCells = 4;
    std::vector<Vertex> vertices;
    std::vector<uint32_t> indices;
    for (uint32_t z = 0; z <= kCells; ++z)
        for (uint32_t x = 0; x <= kCells; ++x)
            vertices.push_back({glm::vec3(kGroundTile * float(x) / kCells, 0.0f, kGroundTile * float(z) / kCells), glm::vec3(0, 1, 0)});
    for (uint32_t z = 0; z < kCells; ++z)
        for (uint32_t x = 0; x < kCells; ++x) {
            uint32_t a = z * (kCells + 1) + x;
            indices.insert(indices.end(), {a, a + kCells + 1, a + 1, a + 1, a + kCells + 1, a + kCells + 2});
        }
    uint32_t mesh = scene.addMesh(vertices, indices);
    const uint32_t tiles = std::max(1u, uint32_t(std::lround(size / kGroundTile)));
    const float origin = -0.5f * kGroundTile * float(tiles);
    for (uint32_t z = 0; z < tiles; ++z)
        for (uint32_t x = 0; x < tiles; ++x) {
            glm::mat4 at = glm::translate(glm::mat4(1.0f), glm::vec3(origin + kGroundTile * float(x), 0.0f, origin + kGroundTile * float(z)));
            uint32_t color = (x + z) % 2 ? packColor(0.46f, 0.50f, 0.42f) : packColor(0.52f, 0.55f, 0.47f);
            scene.addObject(mesh, at, color);
        }
    return scene;
}

}  // namespace tessera
