#include "test_scenes.h"

#include <cmath>
#include <vector>

#include <glm/gtc/matrix_transform.hpp>

#include "util/split_mix.h"

namespace tessera::test {

namespace {

using Random = SplitMix64;

uint32_t addBox(Scene& scene)
{
    std::vector<Vertex> vertices;
    std::vector<uint32_t> indices;
    for (int axis = 0; axis < 3; ++axis) {
        for (int sign = -1; sign <= 1; sign += 2) {
            glm::vec3 n(0.0f);
            n[axis] = float(sign);
            glm::vec3 u(0.0f), v(0.0f);
            u[(axis + 1) % 3] = 1.0f;
            v[(axis + 2) % 3] = 1.0f;
            uint32_t base = uint32_t(vertices.size());
            for (int k = 0; k < 4; ++k) {
                float a = (k & 1) ? 1.0f : -1.0f, b = (k & 2) ? 1.0f : -1.0f;
                vertices.push_back({n + u * a + v * b, n});
            }
            uint32_t quad[6] = {0, 1, 3, 0, 3, 2};
            for (uint32_t q : quad) indices.push_back(base + q);
        }
    }
    return scene.addMesh(vertices, indices);
}

uint32_t addSphere(Scene& scene, uint32_t rings, uint32_t segments)
{
    std::vector<Vertex> vertices;
    std::vector<uint32_t> indices;
    for (uint32_t r = 0; r <= rings; ++r) {
        float theta = float(r) / float(rings) * 3.14159265f;
        for (uint32_t s = 0; s <= segments; ++s) {
            float phi = float(s) / float(segments) * 6.2831853f;
            glm::vec3 p(std::sin(theta) * std::cos(phi), std::cos(theta), std::sin(theta) * std::sin(phi));
            vertices.push_back({p, p});
        }
    }
    for (uint32_t r = 0; r < rings; ++r) {
        for (uint32_t s = 0; s < segments; ++s) {
            uint32_t a = r * (segments + 1) + s, b = a + segments + 1;
            uint32_t tri[6] = {a, b, a + 1, a + 1, b, b + 1};
            indices.insert(indices.end(), tri, tri + 6);
        }
    }
    return scene.addMesh(vertices, indices);
}

}  // namespace

Scene threeQuadInstances()
{
    Scene scene;
    Vertex v[4] = {{{0, 0, 0}, {0, 0, 1}}, {{1, 0, 0}, {0, 0, 1}}, {{1, 1, 0}, {0, 0, 1}}, {{0, 1, 0}, {0, 0, 1}}};
    uint32_t i[6] = {0, 1, 2, 0, 2, 3};
    uint32_t quad = scene.addMesh(v, i);
    scene.addObject(quad, glm::mat4(1.0f), packColor(1, 0, 0));
    scene.addObject(quad, glm::translate(glm::mat4(1.0f), {5, 0, 0}), packColor(0, 1, 0));
    scene.addObject(quad, glm::scale(glm::mat4(1.0f), {2, 3, 1}), packColor(0, 0, 1));
    return scene;
}

Scene randomScene(uint32_t count, uint64_t seed, float extent)
{
    Scene scene;
    scene.name = "random test scene";
    Random random{seed};
    uint32_t meshes[3] = {addBox(scene), addSphere(scene, 12, 24), addSphere(scene, 5, 8)};
    for (uint32_t i = 0; i < count; ++i) {
        glm::vec3 position(random.uniform(-extent, extent), random.uniform(-extent * 0.3f, extent * 0.3f),
                           random.uniform(-extent, extent));
        glm::mat4 m = glm::translate(glm::mat4(1.0f), position);
        m = glm::rotate(m, random.uniform(0.0f, 6.28f), glm::normalize(glm::vec3(random.uniform(-1, 1), 1.0f, random.uniform(-1, 1))));
        glm::vec3 scale(random.uniform(0.2f, 1.5f), random.uniform(0.2f, 1.5f), random.uniform(0.2f, 1.5f));
        if (random.next() % 5 == 0) scale.x = -scale.x;  // mirrored instance
        m = glm::scale(m, scale);
        uint32_t color = packColor(random.uniform(0.2f, 1.0f), random.uniform(0.2f, 1.0f), random.uniform(0.2f, 1.0f));
        scene.addObject(meshes[random.next() % 3], m, color);
    }
    return scene;
}

}  // namespace tessera::test
