#version 450
// Mesh reformation (docs/algorithms.md 4): one thread per triangle of a draw chunk. Each index of
// the selected prefix follows the collapse chain until it lies below the object's vNum
// (`while (i >= vNum) i = collapse_to[i]`), then becomes the pool position of that vertex,
// so the draw reads vertices straight from the pages they were streamed into.
#extension GL_GOOGLE_include_directive : require
#include "config.h"
#include "buffers.h"

layout(local_size_x = TESSERA_REFORM_GROUP_SIZE) in;
layout(push_constant) uniform Push { ReformConstants reform; };

uint pageOf(uint entry)
{
    return Words(reform.page_table).words[entry];
}

Words page(uint index)
{
    return Words(reform.pool + uint64_t(index) * TESSERA_PAGE_BYTES);
}

void main()
{
    uint c = gl_WorkGroupID.x + gl_WorkGroupID.y * TESSERA_MAX_GROUPS_X;
    if (c >= reform.chunk_count) return;
    DrawChunk chunk = DrawChunks(reform.chunks).chunks[c];
    uint t = gl_LocalInvocationID.x;
    if (t >= chunk.triangle_count) return;
    DrawJob job = DrawJobs(reform.jobs).jobs[chunk.job];
    Words triangles = page(pageOf(job.triangle_pages + chunk.first_triangle / TESSERA_PAGE_TRIANGLES));
    Words reformed = Words(reform.pool + uint64_t(chunk.output_word) * 4);
    for (uint corner = 0; corner < 3; ++corner) {
        uint i = triangles.words[t * 3 + corner];
        while (i >= job.vertex_count)
            i = page(pageOf(job.collapse_pages + i / TESSERA_PAGE_WORDS)).words[i % TESSERA_PAGE_WORDS];
        if (job.skinned_first != TESSERA_NOT_SKINNED) {
            // A crowd instance draws its skinned copy of the vertex (skin.comp.glsl).
            reformed.words[t * 3 + corner] = job.skinned_first + i;
            continue;
        }
        uint vertex_page = pageOf(job.vertex_pages + i / TESSERA_PAGE_VERTICES);
        reformed.words[t * 3 + corner] = vertex_page * TESSERA_PAGE_VERTICES + i % TESSERA_PAGE_VERTICES;
    }
}
