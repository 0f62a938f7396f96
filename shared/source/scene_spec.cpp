#include "source/scene_spec.h"

#include <algorithm>
#include <cctype>
#include <system_error>

#include "cache/scene_cache.h"
#include "scene/ground.h"
#include "util/error.h"
#include "util/parse.h"

namespace tessera {

namespace {

PlantParams parsePlantSpec(const std::string& spec)
{
    PlantParams params;
    std::string_view rest = std::string_view(spec).substr(5);  // after "plant"
    if (!rest.empty()) {
        if (rest.front() != ':') failInput("scene '{}': expected plant or plant:SIZE[:SEED]", spec);
        rest.remove_prefix(1);
        size_t colon = rest.find(':');
        params.triangles = parseCount(rest.substr(0, colon), "scene " + spec + ": SIZE");
        if (colon != std::string_view::npos)
            params.seed = parseCount(rest.substr(colon + 1), "scene " + spec + ": SEED");
    }
    if (params.triangles < 1000) failInput("scene '{}': a plant needs at least 1000 triangles", spec);
    if (params.triangles > 2'000'000'000ull) failInput("scene '{}': at most 2G triangles", spec);
    return params;
}

float parseGroundSpec(const std::string& spec)
{
    std::string_view rest = std::string_view(spec).substr(6);  // after "ground"
    if (rest.empty()) return 200.0f;
    if (rest.front() != ':') failInput("scene '{}': expected ground or ground:SIZE (metres)", spec);
    uint64_t size = parseCount(rest.substr(1), "scene " + spec + ": SIZE");
    if (size < uint64_t(kGroundTile) || size > uint64_t(kMaxGroundSize))
        failInput("scene '{}': the ground is {} to {} metres wide", spec, kGroundTile, kMaxGroundSize);
    return float(size);
}

}  // namespace

SceneSpec parseSceneSpec(std::string_view text)
{
    SceneSpec out;
    out.text = std::string(text);
    const std::string& spec = out.text;
    if (spec == "ground" || spec.starts_with("ground:")) {
        out.format = SceneFormat::Ground;
        out.ground_size = parseGroundSpec(spec);
        return out;
    }
    if (spec == "plant" || spec.starts_with("plant:")) {
        out.format = SceneFormat::Plant;
        out.plant = parsePlantSpec(spec);
        return out;
    }
    out.file = spec;
    std::string ext = out.file.extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
    std::error_code ec;
    if (!std::filesystem::is_regular_file(out.file, ec))
        failInput("{}: no such file (scenes are plant, plant:SIZE[:SEED], ground[:SIZE], or a .gltf, .glb, .ply or .tcache file)", spec);
    if (ext == kSceneCacheExtension || isSceneCacheFile(out.file)) out.format = SceneFormat::Cache;
    else if (ext == ".gltf" || ext == ".glb") out.format = SceneFormat::Gltf;
    else if (ext == ".ply") out.format = SceneFormat::Ply;
    else failInput("{}: unknown scene format '{}' (expected .gltf, .glb, .ply or .tcache)", spec, ext);
    return out;
}

}  // namespace tessera
