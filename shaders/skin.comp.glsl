#version 450
// Skinning of the crowd (dissertation ch. 5.4.3, fig. 5.4): one thread per selected vertex of an
// instance. Vertex i (< the instance's vNum) is read from the pool page it was streamed into,
// blended by its character's weights over the instance's pose block, and written to
// skinned[skinned_first + i]: the selected vertices of all instances one after another, at
// offsets the CPU took from prefix sums of their vNum. Reformation then points the instance's
// indices there. The arithmetic is crowd/animation.cpp's skinVertex (within rounding: the
// test allows 1e-4 of the character's size).
#extension GL_GOOGLE_include_directive : require
#include "config.h"
#include "buffers.h"

layout(local_size_x = TESSERA_SKIN_GROUP_SIZE) in;
layout(push_constant) uniform Push { SkinConstants skin; };

uint pageOf(uint entry)
{
    return Words(skin.page_table).words[entry];
}

void main()
{
    uint c = gl_WorkGroupID.x + gl_WorkGroupID.y * TESSERA_MAX_GROUPS_X;
    if (c >= skin.chunk_count) return;
    SkinChunk chunk = SkinChunks(skin.chunks).chunks[c];
    if (gl_LocalInvocationID.x >= chunk.vertex_count) return;
    DrawJob job = DrawJobs(skin.jobs).jobs[chunk.job];
    uint i = chunk.first_vertex + gl_LocalInvocationID.x;

    Floats vertex = Floats(skin.pool + uint64_t(pageOf(job.vertex_pages + i / TESSERA_PAGE_VERTICES)) * TESSERA_PAGE_BYTES +
                           uint64_t(i % TESSERA_PAGE_VERTICES) * 24);
    vec4 p = vec4(vertex.values[0], vertex.values[1], vertex.values[2], 1.0);
    vec3 n = vec3(vertex.values[3], vertex.values[4], vertex.values[5]);

    // Four influences, unrolled and without branches (an unused one weighs 0 on joint 0): a
    // private array indexed in a loop costs scratch memory on CPU devices.
    Words weights = Words(skin.skin + uint64_t(job.skin_first + i) * 24);
    uint joints01 = weights.words[0], joints23 = weights.words[1];
    vec4 w = vec4(uintBitsToFloat(weights.words[2]), uintBitsToFloat(weights.words[3]), uintBitsToFloat(weights.words[4]),
                  uintBitsToFloat(weights.words[5]));
    Vec4s m0 = Vec4s(skin.poses + uint64_t(job.pose_first + (joints01 & 0xffffu)) * 48);
    Vec4s m1 = Vec4s(skin.poses + uint64_t(job.pose_first + (joints01 >> 16)) * 48);
    Vec4s m2 = Vec4s(skin.poses + uint64_t(job.pose_first + (joints23 & 0xffffu)) * 48);
    Vec4s m3 = Vec4s(skin.poses + uint64_t(job.pose_first + (joints23 >> 16)) * 48);
    vec4 row0 = m0.values[0] * w.x + m1.values[0] * w.y + m2.values[0] * w.z + m3.values[0] * w.w;
    vec4 row1 = m0.values[1] * w.x + m1.values[1] * w.y + m2.values[1] * w.z + m3.values[1] * w.w;
    vec4 row2 = m0.values[2] * w.x + m1.values[2] * w.y + m2.values[2] * w.z + m3.values[2] * w.w;
    vec3 position = vec3(dot(row0, p), dot(row1, p), dot(row2, p));
    vec3 normal = vec3(dot(row0.xyz, n), dot(row1.xyz, n), dot(row2.xyz, n));
    float len = length(normal);
    normal = len > 0.0 ? normal / len : n;

    OutFloats out_vertex = OutFloats(skin.skinned + uint64_t(job.skinned_first + i) * 24);
    out_vertex.values[0] = position.x;
    out_vertex.values[1] = position.y;
    out_vertex.values[2] = position.z;
    out_vertex.values[3] = normal.x;
    out_vertex.values[4] = normal.y;
    out_vertex.values[5] = normal.z;
}
