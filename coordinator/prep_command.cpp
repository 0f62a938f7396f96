#include "prep_command.h"

#include <chrono>
#include <filesystem>
#include <memory>
#include <thread>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "source/cached_scene.h"
#include "cache/scene_cache.h"
#include "source/scene_input_hash.h"
#include "source/scene_source.h"
#include "util/error.h"
#include "util/process_memory.h"
#include "util/time.h"

namespace tessera {

namespace {

struct PrepOptions {
    std::string spec;
    std::string out;
    std::string cache_dir;
    uint32_t threads = 0;
};

void runPrep(const PrepOptions& options)
{
    auto start = SteadyClock::now();
    // A cache given as the scene is checked and written anew as what it was built from.
    SceneCacheInfo cached;
    const SceneSpec spec = parseSceneSpec(options.spec);
    const bool from_cache = spec.format == SceneFormat::Cache;
    Scene scene = from_cache ? loadSceneCache(options.spec, &cached) : Scene();
    uint64_t hash = from_cache ? cached.input_hash : sceneInputHash(spec);
    std::string source = from_cache ? cached.source : options.spec;
    std::filesystem::path out = options.out;
    if (out.empty()) {
        std::filesystem::path dir = options.cache_dir.empty() ? defaultSceneCacheDir() : std::filesystem::path(options.cache_dir);
        if (dir.empty()) failInput("no cache directory (none of TESSERA_CACHE_DIR, XDG_CACHE_HOME and HOME is set): name one with -o");
        std::error_code ec;
        std::filesystem::create_directories(dir, ec);
        if (!std::filesystem::is_directory(dir))
            failInput("cache directory {}: cannot create it{}", dir.string(), ec ? " (" + ec.message() + ")" : "");
        out = sceneCachePath(dir, hash);
    } else if (std::filesystem::is_directory(out)) {
        failInput("-o {}: is a directory (name the cache file)", options.out);
    } else if (out.has_parent_path() && !std::filesystem::is_directory(out.parent_path())) {
        failInput("-o {}: directory {} does not exist", options.out, out.parent_path().string());
    }

    if (!from_cache) {
        spdlog::info("loading scene {}", options.spec);
        scene = loadScene(spec);
    }
    double load_s = secondsSince(start);
    spdlog::info("loaded in {:.2f} s: {} objects, {} meshes; {}", load_s, scene.objects.size(), scene.meshes.size(),
                 describeMemory(processMemory()));
    auto lod_start = SteadyClock::now();
    uint32_t threads = options.threads ? options.threads : std::max(1u, std::thread::hardware_concurrency());
    preprocessScene(scene, threads);
    double lod_s = secondsSince(lod_start);
    auto write_start = SteadyClock::now();
    uint64_t bytes = writeSceneCache(out, scene, source, hash);
    double write_s = secondsSince(write_start);

    SceneStats s = computeStats(scene.view());
    size_t lod_meshes = 0;
    for (const Mesh& m : scene.meshes) lod_meshes += m.hasLod();
    fmt::print("wrote {}\n", std::filesystem::absolute(out).string());
    fmt::print("scene       {}\n", source);
    fmt::print("objects     {}\n", s.objects);
    fmt::print("meshes      {}\n", s.meshes);
    fmt::print("triangles   {} drawn, {} stored\n", s.triangles, s.stored_triangles);
    uint64_t coarsest = 0;
    for (const Mesh& m : scene.meshes) coarsest += m.hasLod() ? m.min_vertex_count : m.vertex_count;
    fmt::print("lod         {} of {} meshes, {} steps, {} of {} stored vertices at the coarsest\n", lod_meshes, s.meshes,
               scene.lod_steps.size(), coarsest, s.stored_vertices);
    fmt::print("bytes       {} ({:.1f} MiB)\n", bytes, double(bytes) / (1 << 20));
    fmt::print("seconds     {:.2f} (load {:.2f}, lod {:.2f}, write {:.2f})\n", secondsSince(start), load_s, lod_s, write_s);
    fmt::print("memory      {:.2f} GiB resident at the peak\n", double(processMemory().peak_resident_bytes) / double(1 << 30));
}

}  // namespace

void addPrepCommand(CLI::App& app)
{
    auto options = std::make_shared<PrepOptions>();
    CLI::App* command = app.add_subcommand("prep", "Preprocess a scene (LOD) into a cache file that render, info and bench load directly");
    command->add_option("scene", options->spec, "plant, plant:SIZE[:SEED], a .gltf/.glb/.ply file, or a cache to check and copy")->required();
    command->add_option("-o,--out", options->out, "The cache file to write (default: in the cache directory, where render looks)");
    command->add_option("--cache", options->cache_dir, "Cache directory for the default -o");
    command->add_option("--threads", options->threads, "Preprocessing threads (default: every core)")->check(CLI::Range(0u, 1024u));
    command->callback([options] { runPrep(*options); });
}

}  // namespace tessera
