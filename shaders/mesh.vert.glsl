#version 450
#extension GL_GOOGLE_include_directive : require
#include "config.h"
#include "buffers.h"

layout(location = 0) in vec3 in_position;
layout(location = 1) in vec3 in_normal;

layout(push_constant) uniform Push { FrameConstants frame; };

layout(location = 0) out vec3 out_normal;
layout(location = 1) flat out vec3 out_color;

void main()
{
    DrawJob job = DrawJobs(frame.jobs).jobs[gl_InstanceIndex];
    vec4 p = vec4(in_position, 1.0);
    vec3 world = vec3(dot(job.model_rows[0], p), dot(job.model_rows[1], p), dot(job.model_rows[2], p));
    // Normals go through the cofactor matrix: right for non-uniform and mirrored transforms.
    vec3 c0 = vec3(job.model_rows[0].x, job.model_rows[1].x, job.model_rows[2].x);
    vec3 c1 = vec3(job.model_rows[0].y, job.model_rows[1].y, job.model_rows[2].y);
    vec3 c2 = vec3(job.model_rows[0].z, job.model_rows[1].z, job.model_rows[2].z);
    out_normal = mat3(cross(c1, c2), cross(c2, c0), cross(c0, c1)) * in_normal;
    out_color = job.color.rgb;
    gl_Position = frame.view_projection * vec4(world, 1.0);
}
