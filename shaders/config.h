// GPU-visible structs and constants, included by both C++ (worker/) and GLSL (shaders/).
// Layouts are std430; the C++ side static_asserts the sizes.
#ifndef TESSERA_SHADERS_CONFIG_H
#define TESSERA_SHADERS_CONFIG_H

#ifdef __cplusplus
#include <cstdint>
#include <glm/glm.hpp>
namespace tessera::gpu {
using vec4 = glm::vec4;
using mat4 = glm::mat4;
using uint = uint32_t;
#endif

// One per drawn object, indexed by gl_InstanceIndex (the draw's firstInstance).
struct ObjectData {
    vec4 model_rows[3];  // rows of the affine mesh -> world matrix
    vec4 color;          // base colour, linear 0..1
};

// Per draw, in push constants (at most 128 bytes everywhere).
struct FrameConstants {
    mat4 view_projection;
    vec4 light_direction;  // world space, towards the light, w unused
};

#define TESSERA_VERTEX_BINDING 0
#define TESSERA_OBJECT_SET 0
#define TESSERA_OBJECT_BINDING 0

#ifdef __cplusplus
static_assert(sizeof(ObjectData) == 64);
static_assert(sizeof(FrameConstants) == 80);
}  // namespace tessera::gpu
#endif

#endif
