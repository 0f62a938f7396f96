#pragma once
// Meshes built in code for the LOD tests: each a vertex and an index array, seeded.

#include <cstdint>
#include <vector>

#include "scene/scene.h"

namespace tessera::test {

struct TestMesh {
    std::vector<Vertex> vertices;
    std::vector<uint32_t> indices;
};

// A w x h grid of quads (two triangles each), heights jittered: one boundary loop.
TestMesh randomGrid(uint32_t w, uint32_t h, uint64_t seed);
// A torus of w x h quads with a jittered radius: closed, genus one, no seams.
TestMesh randomTorus(uint32_t w, uint32_t h, uint64_t seed);
// A cube of 6 n x n grids bulged towards a sphere, each face with its own vertices and one
// flat normal: seams along the cube's edges, locked corners, closed in positions.
TestMesh seamedCube(uint32_t n, uint64_t seed);
// A grid with a share of its triangles removed at random: holes, bowties, islands.
TestMesh holedGrid(uint32_t w, uint32_t h, float removed, uint64_t seed);
// Adds input the simplifier must survive: degenerate triangles (repeated index, and distinct
// vertices at one position), unreferenced vertices, exact duplicate vertices in use, and
// triangles used twice.
void addNoise(TestMesh& mesh, uint64_t seed);
// Triangles over few vertices at random: non-manifold everywhere.
TestMesh randomSoup(uint32_t vertices, uint32_t triangles, uint64_t seed);

}  // namespace tessera::test
