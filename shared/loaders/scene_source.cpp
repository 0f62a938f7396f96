#include "loaders/scene_source.h"

#include <algorithm>
#include <cctype>
#include <filesystem>

#include "loaders/gltf_loader.h"
#include "loaders/ply_loader.h"
#include "plant/plant.h"
#include "util/error.h"
#include "util/parse.h"

namespace tessera {

static Scene loadPlantSpec(const std::string& spec)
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
    Scene scene = generatePlant(params);
    scene.name = spec;
    return scene;
}

Scene loadScene(const std::string& spec)
{
    if (spec == "plant" || spec.starts_with("plant:")) return loadPlantSpec(spec);
    std::filesystem::path path(spec);
    std::string ext = path.extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
    std::error_code ec;
    if (!std::filesystem::is_regular_file(path, ec))
        failInput("{}: no such file (scenes are plant, plant:SIZE[:SEED], or a .gltf, .glb or .ply file)", spec);
    if (ext == ".gltf" || ext == ".glb") return loadGltf(path);
    if (ext == ".ply") return loadPly(path);
    failInput("{}: unknown scene format '{}' (expected .gltf, .glb or .ply)", spec, ext);
}

}  // namespace tessera
