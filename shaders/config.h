// GPU-visible structs and constants, included by both C++ (worker/) and GLSL (shaders/).
// Layouts are std430 (buffer references) and push constants; the C++ side static_asserts
// the sizes.
#ifndef TESSERA_SHADERS_CONFIG_H
#define TESSERA_SHADERS_CONFIG_H

#ifdef __cplusplus
#include <cstdint>
#include <glm/glm.hpp>
namespace tessera::gpu {
using vec4 = glm::vec4;
using mat4 = glm::mat4;
using uint = uint32_t;
#else
#extension GL_EXT_shader_explicit_arithmetic_types_int64 : require
#endif

// Device geometry lives in one pool of equal pages (worker/geometry_residency.h). A page holds
// 64 vertices, or 384 32-bit words: 128 triangles of indices, or 384 collapse_to entries.
#define TESSERA_PAGE_BYTES 1536
#define TESSERA_PAGE_WORDS 384
#define TESSERA_PAGE_VERTICES 64
#define TESSERA_PAGE_TRIANGLES 128
// A draw chunk is up to one page of an object's triangles: one reformation workgroup, one
// indirect draw. Chunks' reformed indices are packed into the frame's output pages in order.
#define TESSERA_REFORM_GROUP_SIZE TESSERA_PAGE_TRIANGLES
#define TESSERA_MAX_GROUPS_X 65535

// One per drawn object per frame, written by the CPU; the vertex shader reads it by
// gl_InstanceIndex (the draw's firstInstance), the reformation shader by DrawChunk::job.
struct DrawJob {
    vec4 model_rows[3];   // rows of the affine mesh -> world matrix
    vec4 color;           // base colour, linear 0..1
    uint vertex_count;    // vNum: indices at or above it follow collapse_to
    uint vertex_pages;    // first page-table entry of the mesh's vertex pages
    uint collapse_pages;  // ... of its collapse_to pages
    uint triangle_pages;  // ... of its triangle (index) pages
    // A crowd instance (crowd/crowd_assets.h): its vNum vertices are skinned into the frame's
    // skinned vertices from skinned_first on, and its reformed indices point there.
    uint skinned_first;   // TESSERA_NOT_SKINNED for a static object
    uint pose_first;      // its pose block: the skinning matrix of joint j is poses[pose_first + j]
    uint skin_first;      // its character's weights: vertex i's are skin[skin_first + i]
    uint reserved;
};
#define TESSERA_NOT_SKINNED 0xffffffffu

// One per 64 selected vertices of a crowd instance: one skinning workgroup.
#define TESSERA_SKIN_GROUP_SIZE TESSERA_PAGE_VERTICES
struct SkinChunk {
    uint job;           // into the frame's DrawJobs
    uint first_vertex;  // a multiple of TESSERA_SKIN_GROUP_SIZE
    uint vertex_count;  // 1..TESSERA_SKIN_GROUP_SIZE
    uint reserved;
};

// One per page of an object's selected triangles.
struct DrawChunk {
    uint job;             // into the frame's DrawJobs
    uint first_triangle;  // a multiple of TESSERA_PAGE_TRIANGLES
    uint triangle_count;  // 1..TESSERA_PAGE_TRIANGLES
    uint output_word;     // pool word (4 bytes) where the chunk's reformed indices start
};

// Per draw, in push constants (at most 128 bytes everywhere).
struct FrameConstants {
    mat4 view_projection;
    vec4 light_direction;  // world space, towards the light, w unused
    uint64_t jobs;         // device address of the frame's DrawJobs
};

// The reformation dispatch's push constants.
struct ReformConstants {
    uint64_t pool;        // device address of the page pool
    uint64_t page_table;  // ... of the page table (uint per entry)
    uint64_t jobs;
    uint64_t chunks;
    uint chunk_count;
};

// The skinning dispatch's push constants. skin holds SkinWeights (24 bytes: four 16-bit joints,
// four float weights), poses PoseMatrix (three vec4 rows), skinned Vertex (24 bytes).
struct SkinConstants {
    uint64_t pool;
    uint64_t page_table;
    uint64_t jobs;
    uint64_t chunks;      // SkinChunks
    uint64_t skin;
    uint64_t poses;
    uint64_t skinned;
    uint chunk_count;
};

#define TESSERA_VERTEX_BINDING 0

#ifdef __cplusplus
static_assert(sizeof(DrawJob) == 96);
static_assert(sizeof(SkinChunk) == 16);
static_assert(sizeof(SkinConstants) == 64);
static_assert(sizeof(DrawChunk) == 16);
static_assert(sizeof(FrameConstants) == 88);
static_assert(sizeof(ReformConstants) == 40);
static_assert(TESSERA_PAGE_VERTICES * 24 == TESSERA_PAGE_BYTES);
static_assert(TESSERA_PAGE_TRIANGLES * 3 * 4 == TESSERA_PAGE_BYTES && TESSERA_PAGE_WORDS * 4 == TESSERA_PAGE_BYTES);
}  // namespace tessera::gpu
#endif

#endif
