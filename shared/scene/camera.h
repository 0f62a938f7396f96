#pragma once
// The camera every worker starts a frame with, and the one full-screen projection every
// pixel's projection is derived from, the same way by everyone (scene/canvas.h).
//
// Conventions: world Y-up, right-handed; Vulkan clip space (y down, depth 0..1); reversed-Z
// with an infinite far plane (depth = near / distance), so that walkthroughs of kilometre
// sites keep depth precision close to the camera.

#include <string_view>

#include <glm/glm.hpp>

#include "scene/aabb.h"

namespace tessera {

struct Camera {
    glm::vec3 eye{0.0f, 0.0f, 5.0f};
    glm::vec3 target{0.0f};
    glm::vec3 up{0.0f, 1.0f, 0.0f};
    float fov_y_degrees = 60.0f;
    float near_plane = 0.05f;
};

// A three-quarter view from above one corner that shows the whole of `bounds`.
Camera defaultCamera(const Aabb& bounds, float aspect);

glm::mat4 viewMatrix(const Camera& camera);
glm::mat4 projectionMatrix(const Camera& camera, float aspect);
inline glm::mat4 viewProjection(const Camera& camera, float aspect)
{
    return projectionMatrix(camera, aspect) * viewMatrix(camera);
}

// "EX,EY,EZ,TX,TY,TZ[,FOV]" -> a camera (up +Y, near plane from the distance scale).
// Throws InputError on malformed text, a non-finite value, eye == target or a FOV outside (0, 180).
Camera parseCamera(std::string_view text, const Aabb& bounds);

}  // namespace tessera
