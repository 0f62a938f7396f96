#include "scene/camera_path.h"

#include <algorithm>
#include <array>
#include <cassert>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <numbers>
#include <string>

#include <nlohmann/json.hpp>

#include "util/error.h"
#include "util/file.h"
#include "util/json_error.h"

namespace tessera {
const Camera& CameraPath::at(uint64_t frame) const
{
    assert(!frames.empty());
    return frames[static_cast<size_t>(frame % frames.size())];
}

// defaultCamera's near plane (camera.cpp), capped at 1% of the scale so that close-ups of
// very small scenes are not clipped.
float pathNearPlane(float size)
{
    return std::max(std::min(std::max(1e-3f, size * 1e-5f), size * 1e-2f), std::numeric_limits<float>::min());
}

// ---------------------------------------------------------------------------------------------
// The file format.

namespace {

// Floats as floats: written shortest-round-trip (Grisu2) and read with strtof, so save then
// load gives back the same bits. Keys keep their order when written.
using Json = nlohmann::basic_json<nlohmann::ordered_map, std::vector, std::string, bool, std::int64_t, std::uint64_t, float>;

constexpr const char* kFormat = "tessera-camera-path";
constexpr int64_t kVersion = 1;
constexpr uint64_t kMaxFileBytes = 256ull << 20;

[[noreturn]] void fail(const std::filesystem::path& file, std::string_view problem)
{
    std::string message = file.string() + ": " + std::string(problem);
    // One line for the user, whatever the file name or the JSON held.
    std::replace_if(message.begin(), message.end(), [](char c) { return static_cast<unsigned char>(c) < 0x20; }, ' ');
    throw InputError(message);
}

// A JSON value for an error message, cut short.
std::string shortText(const Json& value)
{
    std::string text = value.dump();
    return text.size() <= 40 ? text : text.substr(0, 37) + "...";
}

std::string cameraProblem(const Camera& camera)
{
    glm::vec3 view = camera.target - camera.eye;
    float distance = glm::length(view), up_length = glm::length(camera.up);
    if (camera.eye == camera.target) return "position and target are the same point";
    if (!(distance > 0.0f)) return "position and target are too close together";
    if (!std::isfinite(distance)) return "position and target are too far apart";
    if (!(up_length > 0.0f) || !std::isfinite(up_length)) return "up is zero or too small";
    if (std::abs(glm::dot(view / distance, camera.up / up_length)) > 0.9999f) return "up is parallel to the view direction";
    if (!(camera.fov_y_degrees > 0.0f && camera.fov_y_degrees < 180.0f))
        return fmt::format("fov {} is outside (0, 180)", camera.fov_y_degrees);
    if (!(camera.near_plane > 0.0f)) return fmt::format("near {} is not > 0", camera.near_plane);
    return {};
}

template <typename Problem>
float readNumber(const Json& frame, const char* key, const Problem& problem)
{
    const Json& value = frame.at(key);
    if (!value.is_number()) problem(fmt::format("\"{}\" must be a number, got {}", key, shortText(value)));
    float number = value.get<float>();
    if (!std::isfinite(number)) problem(fmt::format("\"{}\" is not a finite float", key));
    return number;
}

template <typename Problem>
glm::vec3 readVector(const Json& frame, const char* key, const Problem& problem)
{
    const Json& value = frame.at(key);
    if (!value.is_array() || value.size() != 3)
        problem(fmt::format("\"{}\" must be an array of 3 numbers, got {}", key, shortText(value)));
    glm::vec3 v;
    for (int i = 0; i < 3; ++i) {
        const Json& element = value[static_cast<size_t>(i)];
        if (!element.is_number()) problem(fmt::format("\"{}\" must be an array of 3 numbers, got {}", key, shortText(value)));
        v[i] = element.get<float>();
        if (!std::isfinite(v[i])) problem(fmt::format("\"{}\" has a value that is not a finite float", key));
    }
    return v;
}

}  // namespace

CameraPath loadCameraPath(const std::filesystem::path& file)
{
    std::string text = readSmallFile(file, kMaxFileBytes, "camera path");
    return parseCameraPath(text, file);
}

CameraPath parseCameraPath(std::string_view text, const std::filesystem::path& file)
{
    Json root;
    try {
        root = Json::parse(text);
    } catch (const Json::exception& e) {
        fail(file, "not valid JSON: " + jsonErrorText(e));
    }
    if (!root.is_object()) fail(file, fmt::format("expected a JSON object with \"format\": \"{}\"", kFormat));
    for (const auto& [key, value] : root.items())
        if (key != "format" && key != "version" && key != "frames") fail(file, fmt::format("unknown field \"{}\"", key));
    if (!root.contains("format")) fail(file, fmt::format("\"format\" is missing (expected \"{}\")", kFormat));
    if (root["format"] != kFormat) fail(file, fmt::format("\"format\" is {}, expected \"{}\"", shortText(root["format"]), kFormat));
    if (!root.contains("version")) fail(file, "\"version\" is missing");
    const Json& version = root["version"];
    if (!version.is_number_integer() || version.get<int64_t>() != kVersion)
        fail(file, fmt::format("unsupported version {} (this build reads version {})", shortText(version), kVersion));
    if (!root.contains("frames")) fail(file, "\"frames\" is missing");
    const Json& frames = root["frames"];
    if (!frames.is_array()) fail(file, fmt::format("\"frames\" must be an array, got {}", shortText(frames)));
    if (frames.empty()) fail(file, "\"frames\" is empty: a path needs at least one frame");

    CameraPath path;
    path.frames.reserve(frames.size());
    std::vector<size_t> without_near;
    Aabb extent;  // of all positions and targets: the distance scale for a missing near
    for (size_t i = 0; i < frames.size(); ++i) {
        auto problem = [&](const std::string& what) { fail(file, fmt::format("frame {}: {}", i, what)); };
        const Json& frame = frames[i];
        if (!frame.is_object()) problem(fmt::format("expected an object, got {}", shortText(frame)));
        for (const auto& [key, value] : frame.items())
            if (key != "position" && key != "target" && key != "up" && key != "fov" && key != "near")
                problem(fmt::format("unknown field \"{}\"", key));
        for (const char* key : {"position", "target", "up", "fov"})
            if (!frame.contains(key)) problem(fmt::format("\"{}\" is missing", key));
        Camera camera;
        camera.eye = readVector(frame, "position", problem);
        camera.target = readVector(frame, "target", problem);
        camera.up = readVector(frame, "up", problem);
        camera.fov_y_degrees = readNumber(frame, "fov", problem);
        if (frame.contains("near")) camera.near_plane = readNumber(frame, "near", problem);
        else without_near.push_back(i);
        std::string bad = cameraProblem(camera);
        if (!bad.empty()) problem(bad);
        extent.extend(camera.eye);
        extent.extend(camera.target);
        path.frames.push_back(camera);
    }
    float near_plane = pathNearPlane(extent.diagonal());
    for (size_t i : without_near) path.frames[i].near_plane = near_plane;
    return path;
}

void saveCameraPath(const CameraPath& path, const std::filesystem::path& file)
{
    assert(!path.frames.empty());
    std::error_code ec;
    std::filesystem::file_status status = std::filesystem::status(file, ec);
    // Opening a FIFO for writing would block until someone reads it.
    if (std::filesystem::exists(status) && !std::filesystem::is_regular_file(status))
        fail(file, std::filesystem::is_directory(status) ? "cannot write file: is a directory" : "cannot write file: is not a regular file");

    std::string text = fmt::format("{{\"format\": \"{}\", \"version\": {}, \"frames\": [\n", kFormat, kVersion);
    for (size_t i = 0; i < path.frames.size(); ++i) {
        const Camera& camera = path.frames[i];
        assert(cameraProblem(camera).empty());
        auto vector = [](glm::vec3 v) { return Json::array({v.x, v.y, v.z}); };
        Json frame = {{"position", vector(camera.eye)}, {"target", vector(camera.target)}, {"up", vector(camera.up)},
                      {"fov", camera.fov_y_degrees}, {"near", camera.near_plane}};
        text += "  " + frame.dump() + (i + 1 < path.frames.size() ? ",\n" : "\n");
    }
    text += "]}\n";

    std::ofstream out(file, std::ios::binary | std::ios::trunc);
    if (!out) fail(file, fmt::format("cannot write file: {}", std::strerror(errno)));
    out.write(text.data(), static_cast<std::streamsize>(text.size()));
    out.close();
    if (!out) fail(file, "cannot write file: write error");
}

}  // namespace tessera
