#include "scene/replicate.h"

#include <string>

#include <glm/gtc/matrix_transform.hpp>

#include "util/error.h"

namespace tessera {

void replicateScene(Scene& scene, uint32_t rows, uint32_t cols)
{
    if (rows == 0 || cols == 0) failInput("--replicate: expected RxC with positive numbers");
    if (uint64_t(rows) * cols * scene.objects.size() > 2'000'000'000ull)
        failInput("--replicate {}x{}: {} objects would be too many", rows, cols, uint64_t(rows) * cols * scene.objects.size());
    if (rows == 1 && cols == 1) return;
    Aabb bounds = scene.bounds();
    glm::vec3 size = bounds.size();
    // A tenth of the extent between copies, as between the dissertation's Power Plant copies.
    glm::vec3 pitch = size * 1.1f;
    // The block's hierarchy serves every copy, moved by the copy's offset.
    if (scene.hierarchy.nodes.empty() || scene.hierarchy.copy_offsets.size() != 1 || !scene.hierarchy.view().covers(scene.objects.size()))
        scene.buildHierarchy();
    std::vector<Object> original = std::move(scene.objects);
    const size_t placed = scene.hierarchy.block_objects;
    scene.objects.clear();
    scene.objects.reserve(original.size() * rows * cols);
    scene.hierarchy.copy_offsets.clear();
    for (uint32_t r = 0; r < rows; ++r)
        for (uint32_t c = 0; c < cols; ++c) scene.hierarchy.copy_offsets.push_back(glm::vec3(pitch.x * float(c), 0.0f, pitch.z * float(r)));
    // Every copy's placed objects, then every copy's proxies (scene/object_hierarchy.h).
    auto place = [&](size_t first, size_t last) {
        for (const glm::vec3& offset : scene.hierarchy.copy_offsets) {
            glm::mat4 shift = glm::translate(glm::mat4(1.0f), offset);
            for (size_t i = first; i < last; ++i) {
                Object copy = original[i];
                copy.transform = shift * copy.transform;
                copy.world_bounds.min += offset;
                copy.world_bounds.max += offset;
                scene.objects.push_back(copy);
            }
        }
    };
    place(0, placed);
    place(placed, original.size());
    scene.name += " replicated " + std::to_string(rows) + "x" + std::to_string(cols);
}

}  // namespace tessera
