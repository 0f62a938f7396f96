#version 450
#extension GL_GOOGLE_include_directive : require
#include "config.h"

layout(push_constant) uniform Push { FrameConstants frame; };

layout(location = 0) in vec3 in_normal;
layout(location = 1) flat in vec3 in_color;

layout(location = 0) out vec4 out_color;

void main()
{
    // Two-sided: CAD surfaces are seen from both sides.
    vec3 n = normalize(in_normal);
    float key = abs(dot(n, frame.light_direction.xyz));
    float sky = 0.5 + 0.5 * n.y;
    out_color = vec4(in_color * (0.18 + 0.62 * key + 0.2 * sky), 1.0);
}
