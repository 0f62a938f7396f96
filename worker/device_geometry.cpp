#include "device_geometry.h"

#include <algorithm>
#include <cstring>

#include <spdlog/spdlog.h>

#include "config.h"
#include "util/error.h"
#include "vk_check.h"

namespace tessera {

namespace {

constexpr uint64_t kStagingBytes = 16ull << 20;
constexpr uint64_t kAllocationSlack = 64ull << 10;  // per buffer: alignment the driver may add
constexpr uint32_t kMinPoolPages = 64;
// Where the budget cannot hold a draw per chunk and canvas block, each chunk has room for two
// indirect draws: a region's objects mostly lie in one canvas block, and those that straddle
// a block edge are drawn once per block (fits() checks).
constexpr uint32_t kDrawsPerChunk = 2;
constexpr uint64_t kChunkRecordBytes = sizeof(gpu::DrawChunk) + kDrawsPerChunk * sizeof(VkDrawIndexedIndirectCommand);

uint32_t chunksOf(uint32_t triangles)
{
    return (triangles + TESSERA_PAGE_TRIANGLES - 1) / TESSERA_PAGE_TRIANGLES;
}

uint32_t skinChunksOf(uint32_t vertices)
{
    return (vertices + TESSERA_SKIN_GROUP_SIZE - 1) / TESSERA_SKIN_GROUP_SIZE;
}

// Packs chunks' reformed indices into output pages in order: a chunk goes where the last one
// ended, or at the start of a new page when it would not fit there (a chunk never straddles
// pages, which need not be adjacent in the pool).
struct OutputPacker {
    uint32_t pages = 0;  // pages begun
    uint32_t used = TESSERA_PAGE_WORDS;  // words used of the last one
    // The page (counted from 0) and word in it where `words` more go.
    std::pair<uint32_t, uint32_t> place(uint32_t words)
    {
        if (used + words > TESSERA_PAGE_WORDS) {
            ++pages;
            used = 0;
        }
        std::pair<uint32_t, uint32_t> at{pages - 1, used};
        used += words;
        return at;
    }
};

gpu::DrawJob drawJobOf(const Object& object)
{
    gpu::DrawJob job{};
    job.skinned_first = TESSERA_NOT_SKINNED;
    glm::mat4 rows = glm::transpose(object.transform);
    for (int r = 0; r < 3; ++r) job.model_rows[r] = rows[r];
    job.color = glm::vec4(float(object.color & 0xff), float((object.color >> 8) & 0xff), float((object.color >> 16) & 0xff),
                          float(object.color >> 24)) / 255.0f;
    return job;
}

// Carries out the residency's page writes: straight into the pool where it is mapped,
// otherwise through the staging buffer, a batch of copies per fill.
void executeWrites(DeviceGeometry& g, const Device& device, CommandContext& upload)
{
    if (g.writes.empty()) return;
    auto* pool = static_cast<std::byte*>(g.pool.data);
    if (pool) {
        for (const PageWrite& w : g.writes) std::memcpy(pool + uint64_t(w.page) * kPageBytes + w.offset, w.source, w.bytes);
        return;
    }
    std::vector<VkBufferCopy> copies;
    VkDeviceSize used = 0;
    auto flush = [&] {
        if (copies.empty()) return;
        VkCommandBuffer commands = beginCommands(device, upload);
        vkCmdCopyBuffer(commands, g.staging.buffer, g.pool.buffer, uint32_t(copies.size()), copies.data());
        submitAndWait(device, upload);
        copies.clear();
        used = 0;
    };
    for (const PageWrite& w : g.writes) {
        if (used + w.bytes > g.staging.size) flush();
        std::memcpy(static_cast<std::byte*>(g.staging.data) + used, w.source, w.bytes);
        copies.push_back({used, uint64_t(w.page) * kPageBytes + w.offset, w.bytes});
        used += (w.bytes + 15) / 16 * 16;
    }
    flush();
}

}  // namespace

void planFrame(const SceneView& scene, const LodSelection& lod, const Canvas& canvas, const PixelRect& region,
               FrameDemand& out)
{
    out.objects.clear();
    out.needs.assign(scene.meshes.size(), MeshPrefix{});
    out.geometry_pages = out.chunks = out.output_pages = out.triangles = out.bytes = out.block_draws = 0;
    out.skinned_vertices = out.skin_chunks = 0;
    const size_t crowd_first = scene.staticObjects().size();
    out.blocks = blocksOf(canvas, region);
    // (block, object) pairs, gathered object-major and regrouped block-major below.
    out.block_begin.assign(out.blocks.size() + 1, 0);
    out.pairs.clear();
    OutputPacker packer;
    for (const ObjectFootprint& f : lod.footprints) {
        ScreenExtent extent{ScreenExtent::Kind::Partial, {f.x0, f.y0}, {f.x1, f.y1}};
        if (!mayCover(extent, region)) continue;
        uint32_t j = uint32_t(out.objects.size());
        for (size_t b = 0; b < out.blocks.size(); ++b)
            if (mayCover(extent, out.blocks[b].part)) {
                out.pairs.push_back(uint32_t(b));
                out.pairs.push_back(j);
                ++out.block_begin[b + 1];
                out.block_draws += chunksOf(lod.triangles[f.object]);
            }
        uint32_t vnum = lod.vertices[f.object], tnum = lod.triangles[f.object];
        uint32_t m = scene.objects[f.object].mesh;
        const Mesh& mesh = scene.meshes[m];
        MeshPrefix& need = out.needs[m];
        need.vertices = std::max(need.vertices, vnum);
        need.triangles = std::max(need.triangles, tnum);
        if (mesh.hasLod() && scene.hasLod()) {
            // Indices in [vNum, referenced) follow collapse_to: those entries must be there.
            uint32_t referenced = scene.lod_steps[mesh.first_vertex + vnum - 1].referenced;
            if (referenced > vnum) need.collapse = std::max(need.collapse, referenced);
        }
        out.objects.push_back(f.object);
        if (f.object >= crowd_first) {
            out.skinned_vertices += vnum;
            out.skin_chunks += skinChunksOf(vnum);
        }
        out.chunks += chunksOf(tnum);
        out.triangles += tnum;
        for (uint32_t first = 0; first < tnum; first += TESSERA_PAGE_TRIANGLES)
            packer.place(3 * std::min<uint32_t>(TESSERA_PAGE_TRIANGLES, tnum - first));
    }
    out.output_pages = packer.pages;
    // A counting sort by block keeps each block's objects in object order.
    for (size_t b = 0; b < out.blocks.size(); ++b) out.block_begin[b + 1] += out.block_begin[b];
    out.block_objects.resize(out.block_begin.back());
    out.next.assign(out.block_begin.begin(), out.block_begin.end() - 1);
    for (size_t i = 0; i < out.pairs.size(); i += 2) out.block_objects[out.next[out.pairs[i]]++] = out.pairs[i + 1];
    for (const MeshPrefix& need : out.needs) {
        out.geometry_pages += pagesFor(need);
        out.bytes += uint64_t(need.vertices) * sizeof(Vertex) + uint64_t(need.collapse) * sizeof(uint32_t) +
                     uint64_t(need.triangles) * 3 * sizeof(uint32_t);
    }
}

void createDeviceGeometry(DeviceGeometry& g, const Device& device, const SceneView& scene, uint64_t budget_bytes,
                          uint64_t triangle_budget, uint32_t canvas_blocks, const CrowdAssetsView* crowd)
{
    g.residency.reset(scene, 0);
    uint64_t table_bytes = std::max<uint64_t>(16, uint64_t(g.residency.tableEntries()) * sizeof(uint32_t));
    uint64_t slack = 6 * kAllocationSlack;
    if (budget_bytes < table_bytes + slack)
        failInput("device memory budget: {:.1f} MiB left for geometry cannot even hold the page table ({:.1f} MiB)",
                  double(budget_bytes) / double(1 << 20), double(table_bytes) / double(1 << 20));
    uint64_t rest = budget_bytes - table_bytes - slack;

    // The frame records: what a frame can use when that fits in a tenth of the rest (a job per
    // drawn object, at most one per triangle of N; the chunks of N triangles over them; a draw
    // per chunk and canvas block), else that tenth shared between jobs and chunks.
    uint64_t full_chunks = 0;
    for (const Object& object : scene.objects) full_chunks += chunksOf(scene.meshes[object.mesh].triangleCount());
    uint64_t most_jobs = std::max<uint64_t>(1, std::min<uint64_t>(scene.objects.size(), triangle_budget));
    uint64_t most_chunks = std::max<uint64_t>(
        1, triangle_budget == UINT64_MAX ? full_chunks : std::min(full_chunks, triangle_budget / TESSERA_PAGE_TRIANGLES + most_jobs));
    uint64_t draws_per_chunk = std::max<uint32_t>(1, canvas_blocks);
    uint64_t needed = most_jobs * sizeof(gpu::DrawJob) +
                      most_chunks * (sizeof(gpu::DrawChunk) + draws_per_chunk * sizeof(VkDrawIndexedIndirectCommand));
    uint64_t records = 0;
    if (needed <= rest / 10 && most_chunks * draws_per_chunk <= UINT32_MAX) {
        records = needed;
        g.job_capacity = uint32_t(most_jobs);
        g.chunk_capacity = uint32_t(most_chunks);
        g.draw_capacity = uint32_t(most_chunks * draws_per_chunk);
    } else {
        records = rest / 10;
        g.job_capacity = uint32_t(std::min<uint64_t>({scene.objects.size(), records / 2 / sizeof(gpu::DrawJob), UINT32_MAX}));
        g.job_capacity = std::max(g.job_capacity, 1u);
        g.chunk_capacity = uint32_t(std::min<uint64_t>((records - g.job_capacity * sizeof(gpu::DrawJob)) / kChunkRecordBytes, UINT32_MAX));
        g.chunk_capacity = std::max(g.chunk_capacity, 1u);
        g.draw_capacity = uint32_t(std::min<uint64_t>(uint64_t(g.chunk_capacity) * kDrawsPerChunk, UINT32_MAX));
    }
    // Reformed indices are packed chunk after chunk, and a page wastes less than one chunk's
    // room, so N triangles fill at most twice the pages their indices take.
    uint64_t most_output_pages = most_chunks;
    if (triangle_budget != UINT64_MAX)
        most_output_pages = std::min(most_output_pages, 2 * (triangle_budget * 3 * sizeof(uint32_t) / kPageBytes + 1));
    uint64_t staging_reserve = std::min<uint64_t>(kStagingBytes, rest / 20);

    // A crowd: its assets, and the skinned vertices of what N triangles can select of its
    // instances (at most every instance at full detail), within a quarter of the rest.
    uint64_t crowd_bytes = 0, most_skinned = 0;
    const bool has_crowd = crowd && scene.crowd_objects > 0;
    if (has_crowd) {
        uint64_t full = 0;
        for (const Object& object : scene.crowdObjects()) full += scene.meshes[object.mesh].vertex_count;
        most_skinned = triangle_budget == UINT64_MAX ? full : std::min(full, triangle_budget);
        uint64_t assets = crowd->skin.size_bytes() + crowd->poses.size_bytes() + 2 * kAllocationSlack;
        uint64_t per_vertex = sizeof(Vertex) + sizeof(gpu::SkinChunk);  // a chunk per vertex at worst, one per 64 mostly
        if (assets + rest / 8 > rest)
            failInput("device memory budget: {:.1f} MiB cannot hold the crowd's weights and poses ({:.1f} MiB)",
                      double(budget_bytes) / double(1 << 20), double(assets) / double(1 << 20));
        most_skinned = std::max<uint64_t>(1, std::min(most_skinned, (rest / 4) / per_vertex));
        g.skinned_capacity = most_skinned;
        g.skin_chunk_capacity = uint32_t(std::min<uint64_t>(most_skinned / TESSERA_SKIN_GROUP_SIZE + most_jobs, most_skinned));
        crowd_bytes = assets + most_skinned * sizeof(Vertex) + uint64_t(g.skin_chunk_capacity) * sizeof(gpu::SkinChunk);
    }
    rest -= std::min(rest, crowd_bytes);

    // The pool: the rest, but no more than one buffer can be, nor than the whole scene needs.
    uint64_t full_pages = std::min<uint64_t>(g.chunk_capacity, most_output_pages);
    for (const Mesh& mesh : scene.meshes)
        full_pages += pagesFor({mesh.vertex_count, scene.hasLod() ? mesh.vertex_count : 0, mesh.triangleCount()});
    uint64_t pool_bytes = rest - std::min(rest, records + staging_reserve);
    // Indices and indirect draws address the pool in 32-bit words: at most 16 GiB.
    pool_bytes = std::min({pool_bytes, full_pages * kPageBytes, (uint64_t(1) << 32) * sizeof(uint32_t)});
    if (device.max_allocation_bytes) pool_bytes = std::min(pool_bytes, device.max_allocation_bytes);
    if (device.max_buffer_bytes) pool_bytes = std::min(pool_bytes, device.max_buffer_bytes);
    uint32_t pool_pages = uint32_t(pool_bytes / kPageBytes);
    // A scene whose every page fits in fewer pages needs no more than that.
    if (pool_pages < std::min<uint64_t>(kMinPoolPages, full_pages))
        failInput("device memory budget: {:.1f} MiB left for geometry is too small for a useful page pool",
                  double(budget_bytes) / double(1 << 20));

    uint64_t before = device.allocated_bytes->load(std::memory_order_relaxed);
    const VkBufferUsageFlags address = VK_BUFFER_USAGE_SHADER_DEVICE_ADDRESS_BIT;
    createBuffer(g.pool, device, uint64_t(pool_pages) * kPageBytes,
                 VK_BUFFER_USAGE_VERTEX_BUFFER_BIT | VK_BUFFER_USAGE_INDEX_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT | address,
                 MemoryUse::DeviceLocal, "geometry page pool");
    createBuffer(g.page_table, device, table_bytes, address, MemoryUse::Upload, "geometry page table");
    createBuffer(g.jobs, device, uint64_t(g.job_capacity) * sizeof(gpu::DrawJob), address, MemoryUse::Upload, "draw jobs");
    createBuffer(g.chunks, device, uint64_t(g.chunk_capacity) * sizeof(gpu::DrawChunk), address, MemoryUse::Upload,
                 "draw chunks");
    createBuffer(g.indirect, device, uint64_t(g.draw_capacity) * sizeof(VkDrawIndexedIndirectCommand),
                 VK_BUFFER_USAGE_INDIRECT_BUFFER_BIT, MemoryUse::Upload, "indirect draws");
    if (!g.pool.data)
        createBuffer(g.staging, device, staging_reserve, VK_BUFFER_USAGE_TRANSFER_SRC_BIT, MemoryUse::Upload, "upload staging");
    if (has_crowd) {
        // Read by every skinned vertex; written once, so host-visible memory serves on any device.
        createBuffer(g.skin, device, std::max<uint64_t>(16, crowd->skin.size_bytes()), address, MemoryUse::Upload,
                     "crowd skin weights");
        createBuffer(g.poses, device, std::max<uint64_t>(16, crowd->poses.size_bytes()), address, MemoryUse::Upload,
                     "crowd pose blocks");
        if (!crowd->skin.empty()) std::memcpy(g.skin.data, crowd->skin.data(), crowd->skin.size_bytes());
        if (!crowd->poses.empty()) std::memcpy(g.poses.data, crowd->poses.data(), crowd->poses.size_bytes());
        createBuffer(g.skinned, device, g.skinned_capacity * sizeof(Vertex),
                     VK_BUFFER_USAGE_VERTEX_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_SRC_BIT | address,
                     MemoryUse::DeviceLocal, "crowd skinned vertices");
        createBuffer(g.skin_chunks, device, uint64_t(g.skin_chunk_capacity) * sizeof(gpu::SkinChunk), address,
                     MemoryUse::Upload, "crowd skinning chunks");
    }
    g.allocated_bytes = device.allocated_bytes->load(std::memory_order_relaxed) - before;
    g.residency.reset(scene, pool_pages);
    spdlog::debug("device geometry: {} pages ({:.1f} MiB) of pool, {} jobs, {} chunks, {:.1f} MiB in all", pool_pages,
                  double(pool_pages) * kPageBytes / double(1 << 20), g.job_capacity, g.chunk_capacity,
                  double(g.allocated_bytes) / double(1 << 20));
}

void destroyDeviceGeometry(DeviceGeometry& g, const Device& device)
{
    for (Buffer* b : {&g.pool, &g.page_table, &g.jobs, &g.chunks, &g.indirect, &g.staging, &g.skin, &g.poses, &g.skinned,
                      &g.skin_chunks})
        destroyBuffer(*b, device);
    g = DeviceGeometry{};
}

bool fits(const DeviceGeometry& g, const FrameDemand& demand)
{
    return demand.geometry_pages + demand.output_pages <= g.residency.poolPages() &&
           demand.objects.size() <= g.job_capacity && demand.chunks <= g.chunk_capacity &&
           demand.block_draws <= g.draw_capacity && demand.skinned_vertices <= g.skinned_capacity &&
           demand.skin_chunks <= g.skin_chunk_capacity;
}

StreamStats streamFrame(DeviceGeometry& g, const Device& device, CommandContext& upload, const SceneView& scene,
                        const LodSelection& lod, const FrameDemand& demand, const CrowdFrame* crowd)
{
    if (!fits(g, demand)) throw std::logic_error("streamFrame: the demand does not fit the device geometry");
    StreamStats stats;
    g.writes.clear();
    stats.uploaded_bytes = g.residency.update(demand.needs, g.writes);
    executeWrites(g, device, upload);
    auto [begin, end] = g.residency.takeDirtyRange();
    if (begin < end)
        std::memcpy(static_cast<uint32_t*>(g.page_table.data) + begin, g.residency.pageTable().data() + begin,
                    size_t(end - begin) * sizeof(uint32_t));

    std::span<const uint32_t> output = g.residency.allocateTransient(uint32_t(demand.output_pages));
    OutputPacker packer;
    auto* jobs = static_cast<gpu::DrawJob*>(g.jobs.data);
    auto* chunks = static_cast<gpu::DrawChunk*>(g.chunks.data);
    auto* draws = static_cast<VkDrawIndexedIndirectCommand*>(g.indirect.data);
    auto* skin_chunks = static_cast<gpu::SkinChunk*>(g.skin_chunks.data);
    const size_t crowd_first = scene.staticObjects().size();
    if (scene.crowd_objects > 0 && demand.skinned_vertices > 0 && (!crowd || !skin_chunks))
        throw std::logic_error("streamFrame: a crowd drawn without its CrowdFrame");
    uint32_t c = 0, skinned = 0, s = 0;
    g.first_chunk.resize(demand.objects.size() + 1);
    g.chunk_words.resize(demand.chunks);
    for (uint32_t j = 0; j < demand.objects.size(); ++j) {
        g.first_chunk[j] = c;
        uint32_t o = demand.objects[j];
        const Object& object = scene.objects[o];
        gpu::DrawJob job = drawJobOf(object);
        job.vertex_count = lod.vertices[o];
        job.vertex_pages = g.residency.vertexTable(object.mesh);
        job.collapse_pages = g.residency.collapseTable(object.mesh);
        job.triangle_pages = g.residency.triangleTable(object.mesh);
        if (o >= crowd_first) {
            // Its skinned vertices follow the previous instances' (a prefix sum over vNum).
            job.skinned_first = skinned;
            job.pose_first = crowd->pose_first[o - crowd_first];
            job.skin_first = crowd->assets.characters[crowd->character_of_mesh[object.mesh]].first_skin;
            for (uint32_t first = 0; first < job.vertex_count; first += TESSERA_SKIN_GROUP_SIZE)
                skin_chunks[s++] = {j, first, std::min<uint32_t>(TESSERA_SKIN_GROUP_SIZE, job.vertex_count - first), 0};
            skinned += job.vertex_count;
        }
        jobs[j] = job;
        uint32_t triangles = lod.triangles[o];
        for (uint32_t first = 0; first < triangles; first += TESSERA_PAGE_TRIANGLES, ++c) {
            uint32_t count = std::min<uint32_t>(TESSERA_PAGE_TRIANGLES, triangles - first);
            auto [page, word] = packer.place(3 * count);
            uint32_t first_word = output[page] * TESSERA_PAGE_WORDS + word;
            chunks[c] = {j, first, count, first_word};
            g.chunk_words[c] = first_word;
        }
    }
    g.first_chunk[demand.objects.size()] = c;
    // Each block draws its objects' chunks in object order, as the single worker's blocks do.
    // The draw is rebuilt from the chunk's fields here: the mapped records may be
    // write-combined memory, slow to read back.
    uint32_t d = 0;
    stats.block_first_draw.assign(demand.blocks.size() + 1, 0);
    stats.block_first_crowd_draw.assign(demand.blocks.size(), 0);
    for (size_t b = 0; b < demand.blocks.size(); ++b) {
        stats.block_first_crowd_draw[b] = UINT32_MAX;
        for (uint32_t i = demand.block_begin[b]; i < demand.block_begin[b + 1]; ++i) {
            uint32_t j = demand.block_objects[i];
            // Objects come in order, the crowd's last: its draws are the block's tail.
            if (demand.objects[j] >= crowd_first && stats.block_first_crowd_draw[b] == UINT32_MAX)
                stats.block_first_crowd_draw[b] = d;
            uint32_t triangles = lod.triangles[demand.objects[j]];
            for (uint32_t k = g.first_chunk[j]; k < g.first_chunk[j + 1]; ++k, ++d) {
                uint32_t first = (k - g.first_chunk[j]) * TESSERA_PAGE_TRIANGLES;
                uint32_t count = std::min<uint32_t>(TESSERA_PAGE_TRIANGLES, triangles - first);
                draws[d] = {count * 3, 1, g.chunk_words[k], 0, j};
            }
        }
        stats.block_first_draw[b + 1] = d;
        if (stats.block_first_crowd_draw[b] == UINT32_MAX) stats.block_first_crowd_draw[b] = d;
    }
    stats.jobs = uint32_t(demand.objects.size());
    stats.chunks = c;
    stats.skin_chunks = s;
    return stats;
}

void finishFrame(DeviceGeometry& g)
{
    g.residency.releaseTransient();
}

}  // namespace tessera
