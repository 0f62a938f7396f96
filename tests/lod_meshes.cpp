#include "lod_meshes.h"

#include <cmath>
#include <random>

namespace tessera::test {

namespace {

constexpr float kPi = 3.14159265358979f;

float uniform(std::mt19937_64& rng, float lo, float hi)
{
    return std::uniform_real_distribution<float>(lo, hi)(rng);
}

void addQuad(std::vector<uint32_t>& out, uint32_t a, uint32_t b, uint32_t c, uint32_t d, bool flip)
{
    if (flip) out.insert(out.end(), {a, b, d, b, c, d});
    else out.insert(out.end(), {a, b, c, a, c, d});
}

}  // namespace

TestMesh randomGrid(uint32_t w, uint32_t h, uint64_t seed)
{
    std::mt19937_64 rng(seed);
    TestMesh mesh;
    for (uint32_t y = 0; y <= h; ++y)
        for (uint32_t x = 0; x <= w; ++x)
            mesh.vertices.push_back({{float(x), uniform(rng, -0.3f, 0.3f), float(y)}, {0, 1, 0}});
    for (uint32_t y = 0; y < h; ++y)
        for (uint32_t x = 0; x < w; ++x) {
            uint32_t a = y * (w + 1) + x;
            addQuad(mesh.indices, a, a + w + 1, a + w + 2, a + 1, rng() & 1);
        }
    computeNormals(mesh.vertices, mesh.indices);
    return mesh;
}

TestMesh randomTorus(uint32_t w, uint32_t h, uint64_t seed)
{
    std::mt19937_64 rng(seed);
    TestMesh mesh;
    for (uint32_t j = 0; j < h; ++j)
        for (uint32_t i = 0; i < w; ++i) {
            float u = 2 * kPi * float(i) / float(w), v = 2 * kPi * float(j) / float(h);
            float r = 1.0f + uniform(rng, -0.05f, 0.05f);
            glm::vec3 p((3 + r * std::cos(v)) * std::cos(u), r * std::sin(v), (3 + r * std::cos(v)) * std::sin(u));
            mesh.vertices.push_back({p, {0, 1, 0}});
        }
    for (uint32_t j = 0; j < h; ++j)
        for (uint32_t i = 0; i < w; ++i) {
            uint32_t i1 = (i + 1) % w, j1 = (j + 1) % h;
            addQuad(mesh.indices, j * w + i, j1 * w + i, j1 * w + i1, j * w + i1, rng() & 1);
        }
    computeNormals(mesh.vertices, mesh.indices);
    return mesh;
}

TestMesh seamedCube(uint32_t n, uint64_t seed)
{
    std::mt19937_64 rng(seed);
    TestMesh mesh;
    float bulge = uniform(rng, 0.0f, 0.4f);
    for (int axis = 0; axis < 3; ++axis)
        for (int side = -1; side <= 1; side += 2) {
            glm::vec3 normal(0), u(0), v(0);
            normal[axis] = float(side);
            u[(axis + 1) % 3] = 1;
            v[(axis + 2) % 3] = float(side);  // keeps the faces' winding outward
            uint32_t base = uint32_t(mesh.vertices.size());
            for (uint32_t y = 0; y <= n; ++y)
                for (uint32_t x = 0; x <= n; ++x) {
                    float s = 2 * float(x) / float(n) - 1, t = 2 * float(y) / float(n) - 1;
                    glm::vec3 p = normal + u * s + v * t;
                    p = glm::mix(p, glm::normalize(p) * 1.5f, bulge);
                    mesh.vertices.push_back({p, normal});
                }
            for (uint32_t y = 0; y < n; ++y)
                for (uint32_t x = 0; x < n; ++x) {
                    uint32_t a = base + y * (n + 1) + x;
                    addQuad(mesh.indices, a, a + 1, a + n + 2, a + n + 1, rng() & 1);
                }
        }
    return mesh;
}

TestMesh holedGrid(uint32_t w, uint32_t h, float removed, uint64_t seed)
{
    TestMesh grid = randomGrid(w, h, seed), mesh;
    std::mt19937_64 rng(seed ^ 0x5eed);
    mesh.vertices = grid.vertices;
    for (size_t t = 0; t < grid.indices.size(); t += 3)
        if (uniform(rng, 0, 1) >= removed) mesh.indices.insert(mesh.indices.end(), &grid.indices[t], &grid.indices[t] + 3);
    if (mesh.indices.empty()) mesh.indices.assign(grid.indices.begin(), grid.indices.begin() + 3);
    return mesh;
}

void addNoise(TestMesh& mesh, uint64_t seed)
{
    std::mt19937_64 rng(seed);
    uint32_t n = uint32_t(mesh.vertices.size());
    auto pick = [&] { return uint32_t(rng() % n); };
    for (int i = 0; i < 5; ++i) {  // unreferenced, anywhere in the array
        Vertex v{{uniform(rng, -9, 9), uniform(rng, -9, 9), uniform(rng, -9, 9)}, {1, 0, 0}};
        uint32_t at = uint32_t(rng() % (mesh.vertices.size() + 1));
        mesh.vertices.insert(mesh.vertices.begin() + at, v);
        for (uint32_t& index : mesh.indices) index += index >= at ? 1 : 0;
    }
    n = uint32_t(mesh.vertices.size());
    uint32_t total = uint32_t(mesh.vertices.size());
    for (int i = 0; i < 4; ++i) {  // exact duplicates, then used by a few triangles instead of the original
        uint32_t original = pick();
        mesh.vertices.push_back(mesh.vertices[original]);
        for (size_t c = 0; c < mesh.indices.size(); ++c)
            if (mesh.indices[c] == original && (rng() & 1)) mesh.indices[c] = total;
        ++total;
    }
    for (int i = 0; i < 3; ++i) {  // repeated index
        uint32_t a = pick(), b = pick();
        mesh.indices.insert(mesh.indices.end(), {a, a, b});
    }
    for (int i = 0; i < 2; ++i) {  // distinct vertices at one position
        uint32_t a = pick();
        Vertex copy = mesh.vertices[a];
        copy.normal = -copy.normal;
        mesh.vertices.push_back(copy);
        mesh.indices.insert(mesh.indices.end(), {a, total, pick()});
        ++total;
    }
    size_t triangles = mesh.indices.size() / 3;  // one triangle twice
    size_t t = rng() % triangles;
    mesh.indices.insert(mesh.indices.end(), {mesh.indices[3 * t], mesh.indices[3 * t + 1], mesh.indices[3 * t + 2]});
}

TestMesh randomSoup(uint32_t vertices, uint32_t triangles, uint64_t seed)
{
    std::mt19937_64 rng(seed);
    TestMesh mesh;
    for (uint32_t v = 0; v < vertices; ++v)
        mesh.vertices.push_back({{uniform(rng, 0, 1), uniform(rng, 0, 1), uniform(rng, 0, 1)}, {0, 0, 1}});
    for (uint32_t t = 0; t < triangles; ++t)
        for (int k = 0; k < 3; ++k) mesh.indices.push_back(uint32_t(rng() % vertices));
    return mesh;
}

}  // namespace tessera::test
