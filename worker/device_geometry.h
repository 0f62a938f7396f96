#pragma once
// A worker's device-side geometry under its memory budget (docs/algorithms.md 5): the page pool
// that GeometryResidency manages, the page table the reformation shader reads, and the
// frame's draw records (a DrawJob per drawn object, a DrawChunk and an indirect draw per page
// of its selected triangles). Everything is allocated once, when the budget is split; a frame
// whose demand does not fit is refused by fits(), never allocated for.

#include <cstdint>
#include <vector>

#include <glm/glm.hpp>

#include "scene/footprints.h"
#include "crowd/crowd_assets.h"
#include "geometry_residency.h"
#include "lod/lod_selection.h"
#include "resources.h"
#include "scene/canvas.h"
#include "scene/scene.h"
#include "scene/screen_rect.h"

namespace tessera {

// What one frame of one region asks of the device.
struct FrameDemand {
    std::vector<uint32_t> objects;   // drawn: selected and covering the region, in object order
    // The canvas blocks the region overlaps (scene/canvas.h) and, for block b, the drawn
    // objects (indices into `objects`, in object order) that may cover its part:
    // block_objects[block_begin[b], block_begin[b + 1]).
    std::vector<CanvasBlock> blocks;
    std::vector<uint32_t> block_objects;
    std::vector<uint32_t> block_begin;
    uint64_t block_draws = 0;        // indirect draws of all blocks: a chunk once per block it is drawn in
    std::vector<MeshPrefix> needs;   // per mesh: the longest prefixes its drawn objects use
    uint64_t geometry_pages = 0;     // pages the needs occupy
    uint64_t chunks = 0;             // draw chunks
    uint64_t output_pages = 0;       // pages their reformed indices are packed into
    uint64_t triangles = 0;          // selected triangles of the drawn objects
    uint64_t bytes = 0;              // what the needs hold: the cost of uploading them afresh
    uint64_t skinned_vertices = 0;   // the drawn crowd instances' vNum, summed: the frame's skinned vertices
    uint64_t skin_chunks = 0;        // their skinning workgroups
    std::vector<uint32_t> pairs, next;  // planFrame's scratch, kept to spare allocations each frame
};

// The objects of `lod` that may cover `region` of `canvas` (their footprints within a pixel of
// it: the margin covers rounding between the projection and the rasteriser), what they need,
// and which of them each of the region's canvas blocks draws.
void planFrame(const SceneView& scene, const LodSelection& lod, const Canvas& canvas, const PixelRect& region,
               FrameDemand& out);

// What the device needs to skin a frame's crowd instances (crowd/crowd_assets.h).
inline constexpr uint32_t kNoCharacter = ~0u;
struct CrowdFrame {
    CrowdAssetsView assets;
    std::span<const uint32_t> pose_first;         // per crowd instance: its pose block this frame
    std::span<const uint32_t> character_of_mesh;  // per scene mesh: its character, or kNoCharacter
};

struct DeviceGeometry {
    Buffer pool;        // pages; also the vertex and index buffer of the draws
    Buffer page_table;  // uint per entry, host-written
    Buffer jobs, chunks, indirect;  // the frame's records, host-written
    Buffer staging;     // only where the pool is not host-visible
    // A crowd's: its characters' weights and pose blocks (written once), the frame's skinned
    // vertices (written by the skinning pass, drawn from) and skinning workgroups.
    Buffer skin, poses, skinned, skin_chunks;
    uint64_t skinned_capacity = 0;  // vertices
    uint32_t skin_chunk_capacity = 0;
    GeometryResidency residency;
    uint32_t job_capacity = 0;
    uint32_t chunk_capacity = 0;
    uint32_t draw_capacity = 0;     // indirect draws: chunks times the blocks they are drawn in
    uint64_t allocated_bytes = 0;   // all of the above
    std::vector<PageWrite> writes;  // scratch
    std::vector<uint32_t> first_chunk;  // scratch: per drawn object, its first chunk
    std::vector<uint32_t> chunk_words;  // scratch: per chunk, where its reformed indices start
};

// Splits `budget_bytes` among the page table, the frame records, a staging buffer where needed
// and the pool, never allocating more in total. Throws InputError when the budget cannot hold
// the page table and a useful pool.
// `triangle_budget` is the most triangles a frame selects (UINT64_MAX: any number) and
// `canvas_blocks` the blocks of the canvas drawn into: they bound the draw records and output
// pages, so that a worker takes what its frames can use and not the whole budget.
// With a crowd (scene.crowd_objects > 0 and `crowd` given) its weights and pose blocks are
// uploaded, and room is taken for the skinned vertices of N triangles' instances.
void createDeviceGeometry(DeviceGeometry& result, const Device& device, const SceneView& scene, uint64_t budget_bytes,
                          uint64_t triangle_budget = UINT64_MAX, uint32_t canvas_blocks = 1,
                          const CrowdAssetsView* crowd = nullptr);
void destroyDeviceGeometry(DeviceGeometry& geometry, const Device& device);

// Whether `demand` fits: its geometry plus its output pages in the pool, its records in theirs.
bool fits(const DeviceGeometry& geometry, const FrameDemand& demand);

struct StreamStats {
    uint64_t uploaded_bytes = 0;  // geometry copied into the pool this frame
    uint32_t jobs = 0;
    uint32_t chunks = 0;
    uint32_t skin_chunks = 0;
    // Per block of the demand: its indirect draws are draws [block_first_draw[b], block_first_draw[b + 1]),
    // those from block_first_crowd_draw[b] on the crowd's (drawn from the skinned vertices).
    std::vector<uint32_t> block_first_draw;
    std::vector<uint32_t> block_first_crowd_draw;
};

// Makes the resident set equal the demand's needs (copying only what is missing, through
// `upload` where the pool is not mapped), then writes the frame's jobs, chunks and, block by
// block, indirect draws. Requires fits(). The chunks' output pages stay allocated until
// finishFrame().
// A crowd instance's job points at its pose block and at its place in the skinned vertices, the
// prefix sum of the vNum of the instances before it (dissertation fig. 5.4); `crowd` is needed
// when the scene has a crowd.
StreamStats streamFrame(DeviceGeometry& geometry, const Device& device, CommandContext& upload, const SceneView& scene,
                        const LodSelection& lod, const FrameDemand& demand, const CrowdFrame* crowd = nullptr);
void finishFrame(DeviceGeometry& geometry);

}  // namespace tessera
