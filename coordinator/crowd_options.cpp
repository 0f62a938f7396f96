#include "crowd_options.h"

#include <chrono>
#include <filesystem>

#include <spdlog/spdlog.h>

#include "crowd/procedural_characters.h"
#include "loaders/gltf_character.h"
#include "util/error.h"
#include "util/text.h"
#include "util/time.h"

namespace tessera {

std::vector<Character> loadCharacters(const std::string& list)
{
    std::vector<Character> out;
    if (list.empty()) {
        for (std::string_view name : proceduralCharacterNames()) out.push_back(makeProceduralCharacter(name));
        return out;
    }
    size_t begin = 0;
    while (begin <= list.size()) {
        size_t end = list.find(',', begin);
        if (end == std::string::npos) end = list.size();
        std::string item = list.substr(begin, end - begin);
        if (item.empty()) failInput("--characters: an empty name in '{}'", list);
        std::string extension = std::filesystem::path(item).extension().string();
        if (extension == ".gltf" || extension == ".glb") out.push_back(loadGltfCharacter(item));
        else out.push_back(makeProceduralCharacter(item));
        begin = end + 1;
    }
    return out;
}

std::shared_ptr<const CrowdAssets> prepareCrowd(const std::string& list)
{
    auto start = SteadyClock::now();
    std::vector<Character> characters = loadCharacters(list);
    auto assets = std::make_shared<CrowdAssets>(prepareCrowdAssets(characters));
    uint64_t triangles = 0;
    for (const Mesh& mesh : assets->scene.meshes) triangles += mesh.triangleCount();
    spdlog::info("{} character(s) ({} triangles in all) prepared in {:.2f} s", assets->characters.size(), triangles,
                 secondsSince(start));
    return assets;
}

CrowdSpec crowdOver(const SceneView& scene, uint32_t count, uint64_t seed)
{
    CrowdSpec spec;
    spec.count = count;
    spec.seed = seed;
    spec.area_min = glm::vec2(scene.bounds.min.x, scene.bounds.min.z);
    spec.area_max = glm::vec2(scene.bounds.max.x, scene.bounds.max.z);
    spec.ground_y = scene.bounds.min.y;
    return spec;
}

}  // namespace tessera
