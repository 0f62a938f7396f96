#include "scene_options.h"

#include <chrono>

#include <spdlog/spdlog.h>

#include "scene/replicate.h"
#include "util/parse.h"
#include "util/process_memory.h"
#include "util/time.h"

namespace tessera {

void addReplicateOption(CLI::App& command, SceneOptions& options)
{
    command.add_option("--replicate", options.replicate, "Lay the scene out as an RxC array of copies (e.g. 5x7)");
}

void addCacheOptions(CLI::App& command, SceneOptions& options)
{
    command.add_option("--cache", options.cache_dir,
                       "Directory of preprocessed-scene caches (default: $TESSERA_CACHE_DIR, $XDG_CACHE_HOME/tessera or ~/.cache/tessera)");
    command.add_flag("--no-cache", options.no_cache, "Preprocess the scene in memory; read and write no cache");
}

PreparedScene prepareSceneFromOptions(const SceneOptions& options)
{
    auto [rows, cols] = parseExtent(options.replicate, "--replicate");
    auto start = SteadyClock::now();
    spdlog::info("loading scene {}", options.spec);
    SceneCachePolicy policy;
    policy.enabled = !options.no_cache && options.preprocess;
    policy.preprocess = options.preprocess;
    policy.dir = options.cache_dir;
    policy.map_geometry = options.map_geometry;  // replication copies objects, never geometry
    PreparedScene prepared = prepareScene(parseSceneSpec(options.spec), policy);
    if (prepared.scene.hierarchy.nodes.empty()) prepared.scene.buildHierarchy();  // not preprocessed, or no objects
    replicateScene(prepared.scene, rows, cols);
    double seconds = secondsSince(start);
    spdlog::info("scene ready in {:.2f} s: {} objects, {} meshes; {}", seconds, prepared.scene.objects.size(),
                 prepared.scene.meshes.size(), describeMemory(processMemory()));
    return prepared;
}

Scene loadSceneFromOptions(const SceneOptions& options)
{
    SceneOptions read = options;
    read.map_geometry = false;  // the Scene returned holds all of it
    return std::move(prepareSceneFromOptions(read).scene);
}

}  // namespace tessera
