#version 450
#extension GL_GOOGLE_include_directive : require
#include "config.h"

layout(push_constant) uniform Push { FrameConstants frame; };

layout(location = 0) in vec3 in_normal;
layout(location = 1) flat in vec3 in_color;

layout(location = 0) out vec4 out_color;

void main()
{
    // The shade depends on the normal's line, not its sign: CAD surfaces are seen from both
    // sides and do not agree on which is outside, and a coarse LOD may fold a thin part's face
    // onto the face opposite it (lod/simplify_mesh.h). Interpolated between opposite normals a
    // normal keeps its line; at its one zero it is shaded as seen edge-on.
    vec3 n = in_normal * inversesqrt(max(dot(in_normal, in_normal), 1e-30));
    float key = abs(dot(n, frame.light_direction.xyz));
    float sky = 0.5 + 0.5 * abs(n.y);
    out_color = vec4(in_color * (0.18 + 0.62 * key + 0.2 * sky), 1.0);
}
