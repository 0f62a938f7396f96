#include "crowd_options.h"

#include <chrono>
#include <filesystem>
#include <optional>

#include <spdlog/spdlog.h>

#include "source/cached_scene.h"
#include "cache/crowd_cache.h"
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

std::shared_ptr<const CrowdAssets> prepareCrowd(const std::string& list, bool use_cache, const std::string& cache_dir)
{
    auto start = SteadyClock::now();
    std::vector<Character> characters = loadCharacters(list);
    const uint64_t hash = charactersHash(characters);
    const std::filesystem::path dir = cache_dir.empty() ? defaultSceneCacheDir() : std::filesystem::path(cache_dir);
    const std::filesystem::path file = dir.empty() ? std::filesystem::path() : crowdCachePath(dir, hash);
    std::string problem;
    if (use_cache && !file.empty()) {
        if (std::optional<CrowdAssets> cached = readCrowdCache(file, hash, problem)) {
            spdlog::info("{} character(s) from the cache {} in {:.2f} s", cached->characters.size(), file.string(), secondsSince(start));
            return std::make_shared<CrowdAssets>(std::move(*cached));
        }
        if (!problem.empty()) spdlog::warn("crowd cache {}: {}; preparing the characters again", file.string(), problem);
    }
    auto assets = std::make_shared<CrowdAssets>(prepareCrowdAssets(characters));
    uint64_t triangles = 0;
    for (const Mesh& mesh : assets->scene.meshes) triangles += mesh.triangleCount();
    spdlog::info("{} character(s) ({} triangles in all) prepared in {:.2f} s", assets->characters.size(), triangles,
                 secondsSince(start));
    if (use_cache && !file.empty()) {
        std::error_code ec;
        std::filesystem::create_directories(dir, ec);
        std::string error;
        if (!writeCrowdCache(file, hash, *assets, error)) spdlog::warn("crowd cache {}: not written: {}", file.string(), error);
    }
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
