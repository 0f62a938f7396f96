#include "scene/camera.h"

#include <charconv>
#include <cmath>
#include <string>
#include <vector>

#include <glm/gtc/matrix_transform.hpp>

#include "util/error.h"

namespace tessera {

// Near plane small against the scene, so close-ups are not clipped; reversed-Z keeps the
// precision this costs.
static float nearPlaneFor(const Aabb& bounds)
{
    return std::max(1e-3f, bounds.diagonal() * 1e-5f);
}

// The NDC rectangle around the eight corners of `bounds`, or nothing when one is behind the eye.
static bool cornerExtent(const Camera& camera, const Aabb& bounds, float aspect, glm::vec2& lo, glm::vec2& hi)
{
    glm::mat4 vp = viewProjection(camera, aspect);
    lo = glm::vec2(1e30f);
    hi = glm::vec2(-1e30f);
    for (int c = 0; c < 8; ++c) {
        glm::vec3 p((c & 1) ? bounds.max.x : bounds.min.x, (c & 2) ? bounds.max.y : bounds.min.y,
                    (c & 4) ? bounds.max.z : bounds.min.z);
        glm::vec4 clip = vp * glm::vec4(p, 1.0f);
        if (clip.w <= 0.0f) return false;
        lo = glm::min(lo, glm::vec2(clip) / clip.w);
        hi = glm::max(hi, glm::vec2(clip) / clip.w);
    }
    return true;
}

static bool cornersFit(const Camera& camera, const Aabb& bounds, float aspect)
{
    glm::vec2 lo, hi;
    return cornerExtent(camera, bounds, aspect, lo, hi) && lo.x >= -0.92f && lo.y >= -0.92f && hi.x <= 0.92f && hi.y <= 0.92f;
}

Camera defaultCamera(const Aabb& bounds, float aspect)
{
    Camera camera;
    if (bounds.empty()) return camera;
    float radius = std::max(bounds.diagonal() * 0.5f, 1e-3f);
    float tan_y = std::tan(glm::radians(camera.fov_y_degrees) * 0.5f);
    // From this distance the bounding sphere always fits.
    float far_enough = radius / std::sin(std::atan(tan_y * std::min(1.0f, aspect)));
    glm::vec3 direction = glm::normalize(glm::vec3(-0.3f, 0.42f, 0.86f));
    camera.target = bounds.center();
    camera.near_plane = nearPlaneFor(bounds);
    // A flat site fits much closer than its sphere: bisect for the closest distance at which
    // the box's corners fit, then centre their projection on the screen, and repeat.
    for (int round = 0; round < 4; ++round) {
        float lo = 0.0f, hi = far_enough;
        for (int i = 0; i < 32; ++i) {
            float mid = 0.5f * (lo + hi);
            camera.eye = camera.target + direction * mid;
            (cornersFit(camera, bounds, aspect) ? hi : lo) = mid;
        }
        camera.eye = camera.target + direction * hi;
        glm::vec2 ndc_lo, ndc_hi;
        if (!cornerExtent(camera, bounds, aspect, ndc_lo, ndc_hi)) break;
        glm::vec2 offset = (ndc_lo + ndc_hi) * 0.5f;
        glm::vec3 right = glm::normalize(glm::cross(-direction, camera.up));
        glm::vec3 up = glm::cross(right, -direction);
        camera.target += right * (offset.x * hi * tan_y * aspect) - up * (offset.y * hi * tan_y);
    }
    return camera;
}

glm::mat4 viewMatrix(const Camera& camera)
{
    return glm::lookAtRH(camera.eye, camera.target, camera.up);
}

glm::mat4 projectionMatrix(const Camera& camera, float aspect)
{
    float f = 1.0f / std::tan(glm::radians(camera.fov_y_degrees) * 0.5f);
    glm::mat4 p(0.0f);
    p[0][0] = f / aspect;
    p[1][1] = -f;  // Vulkan's y points down
    p[2][3] = -1.0f;  // w = distance in front of the camera
    p[3][2] = camera.near_plane;  // z = near, so depth = near / distance
    return p;
}

Camera parseCamera(std::string_view text, const Aabb& bounds)
{
    std::vector<float> values;
    size_t start = 0;
    while (start <= text.size()) {
        size_t comma = text.find(',', start);
        std::string_view field = text.substr(start, comma == std::string_view::npos ? std::string_view::npos : comma - start);
        float value = 0.0f;
        auto [end, ec] = std::from_chars(field.data(), field.data() + field.size(), value);
        if (field.empty() || ec != std::errc() || end != field.data() + field.size() || !std::isfinite(value))
            failInput("--camera: expected EX,EY,EZ,TX,TY,TZ[,FOV] as numbers, got '{}'", text);
        values.push_back(value);
        if (comma == std::string_view::npos) break;
        start = comma + 1;
    }
    if (values.size() != 6 && values.size() != 7)
        failInput("--camera: expected 6 or 7 numbers EX,EY,EZ,TX,TY,TZ[,FOV], got {}", values.size());
    Camera camera;
    camera.eye = {values[0], values[1], values[2]};
    camera.target = {values[3], values[4], values[5]};
    if (values.size() == 7) camera.fov_y_degrees = values[6];
    if (glm::length(camera.target - camera.eye) <= 0.0f) failInput("--camera: the eye and the target are the same point");
    if (camera.fov_y_degrees <= 0.0f || camera.fov_y_degrees >= 180.0f)
        failInput("--camera: the field of view must be between 0 and 180 degrees, got {}", camera.fov_y_degrees);
    glm::vec3 forward = glm::normalize(camera.target - camera.eye);
    if (std::abs(glm::dot(forward, camera.up)) > 0.9999f) camera.up = glm::vec3(0.0f, 0.0f, -1.0f);
    camera.near_plane = nearPlaneFor(bounds);
    return camera;
}

}  // namespace tessera
