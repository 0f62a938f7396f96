#include "wall/render_service.h"

#include <cmath>
#include <cstring>
#include <new>
#include <stdexcept>

#include <fmt/format.h>

#include "util/align.h"
#include "util/text.h"

namespace tessera {

namespace {

constexpr uint64_t kAlign = 64;
constexpr uint32_t kMaxSide = 32768;

uint64_t imageOffset() { return alignUp(sizeof(RenderServiceHeader), kAlign); }

bool finite(const glm::vec3& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }

}  // namespace

size_t renderServiceBytes(uint32_t max_width, uint32_t max_height)
{
    if (max_width == 0 || max_height == 0 || max_width > kMaxSide || max_height > kMaxSide)
        throw std::invalid_argument(fmt::format("render service: frames of {}x{}", max_width, max_height));
    return size_t(imageOffset() + uint64_t(max_width) * max_height * 4);
}

RenderServiceHeader& initializeRenderService(void* memory, size_t bytes, uint32_t max_width, uint32_t max_height)
{
    if (bytes < renderServiceBytes(max_width, max_height)) throw std::invalid_argument("render service: segment too small");
    auto* header = new (memory) RenderServiceHeader{};
    header->magic = kRenderServiceMagic;
    header->version = kRenderServiceVersion;
    header->max_width = max_width;
    header->max_height = max_height;
    header->image_offset = imageOffset();
    header->image_bytes = uint64_t(max_width) * max_height * 4;
    return *header;
}

RenderServiceHeader& checkedRenderService(void* memory, size_t bytes)
{
    if (bytes < sizeof(RenderServiceHeader)) throw std::runtime_error("render service segment: too small for its header");
    auto& header = *std::launder(static_cast<RenderServiceHeader*>(memory));
    auto fail = [](const std::string& why) { throw std::runtime_error("render service segment: " + why); };
    if (header.magic != kRenderServiceMagic || header.version != kRenderServiceVersion) fail("not one of this version");
    if (header.max_width == 0 || header.max_height == 0 || header.max_width > kMaxSide || header.max_height > kMaxSide)
        fail(fmt::format("frames of {}x{}", header.max_width, header.max_height));
    if (header.image_offset != imageOffset() || header.image_bytes != uint64_t(header.max_width) * header.max_height * 4 ||
        header.image_offset + header.image_bytes > bytes)
        fail("its image does not lie inside it");
    if (header.validation > 1) fail(fmt::format("validation {}", header.validation));
    terminatedText(header.scene_segment, "scene segment");
    terminatedText(header.selection_segment, "selection segment");
    return header;
}

ServiceRequest checkedRequest(const RenderServiceHeader& header)
{
    ServiceRequest request;
    std::memcpy(&request, &header.request, sizeof request);
    auto fail = [&](const std::string& why) { throw std::runtime_error(fmt::format("render request {}: {}", request.sequence, why)); };
    if (request.kind > uint32_t(ServiceRequestKind::Stop)) fail(fmt::format("kind {}", request.kind));
    if (request.kind == uint32_t(ServiceRequestKind::Stop)) return request;
    if (request.width == 0 || request.height == 0 || request.width > header.max_width || request.height > header.max_height)
        fail(fmt::format("a {}x{} screen in a service for {}x{}", request.width, request.height, header.max_width, header.max_height));
    if (request.with_selection > 1) fail(fmt::format("with_selection {}", request.with_selection));
    const Camera& c = request.camera;
    if (!finite(c.eye) || !finite(c.target) || !finite(c.up) || !(c.fov_y_degrees > 0.0f && c.fov_y_degrees < 180.0f) ||
        !(c.near_plane > 0.0f && std::isfinite(c.near_plane)) || c.eye == c.target)
        fail("a camera that is not finite or looks nowhere");
    return request;
}

}  // namespace tessera
