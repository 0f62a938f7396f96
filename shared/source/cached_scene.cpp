#include "source/cached_scene.h"

#include <chrono>
#include <cstdlib>
#include <system_error>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "cache/scene_cache.h"
#include "source/scene_input_hash.h"
#include "source/scene_source.h"
#include "lod/far_field.h"
#include "lod/prepare_lod.h"
#include "util/error.h"
#include "util/time.h"

namespace tessera {

std::filesystem::path defaultSceneCacheDir()
{
    auto env = [](const char* name) -> std::string {
        const char* value = std::getenv(name);
        return value ? value : "";
    };
    if (std::string dir = env("TESSERA_CACHE_DIR"); !dir.empty()) return dir;
    // The XDG base directory specification ignores relative paths.
    if (std::filesystem::path xdg = env("XDG_CACHE_HOME"); xdg.is_absolute()) return xdg / "tessera";
    if (std::string home = env("HOME"); !home.empty()) return std::filesystem::path(home) / ".cache" / "tessera";
    return {};
}

std::filesystem::path sceneCachePath(const std::filesystem::path& dir, uint64_t input_hash)
{
    return dir / fmt::format("{:016x}{}", input_hash, kSceneCacheExtension);
}

void preprocessScene(Scene& scene, uint32_t threads)
{
    if (scene.hierarchy.nodes.empty()) scene.buildHierarchy();
    if (!scene.collapse_to.empty()) return;
    // A scene the simplifier cannot take (meshes sharing vertices) still renders, at full detail.
    try {
        prepareLod(scene, threads);
        addFarField(scene, threads);
    } catch (const InputError& e) {
        spdlog::warn("{}; continuing without LOD", e.what());
        scene.collapse_to.clear();
        scene.lod_steps.clear();
        for (Mesh& m : scene.meshes) m.min_vertex_count = 0;
    }
}

namespace {

Scene loadAndPreprocess(const SceneSpec& spec, uint32_t threads)
{
    Scene scene = loadScene(spec);
    preprocessScene(scene, threads);
    return scene;
}

}  // namespace

PreparedScene prepareScene(const SceneSpec& spec, const SceneCachePolicy& policy)
{
    PreparedScene out;
    auto start = SteadyClock::now();
    if (spec.format == SceneFormat::Cache) {
        SceneCacheRead read = policy.map_geometry ? mapSceneCache(spec.file) : readSceneCache(spec.file);
        if (!read.ok()) throw InputError(read.error);
        out.scene = std::move(read.scene);
        out.mapped = std::move(read.mapped);
        out.origin = SceneOrigin::CacheNamed;
        out.cache = spec.file;
        out.note = read.info.source;
        const SceneCacheInfo& info = read.info;
        spdlog::info("using cache {} (built from {}) in {:.2f} s", spec.file.string(), info.source, secondsSince(start));
        return out;
    }
    if (!policy.enabled) {
        out.scene = policy.preprocess ? loadAndPreprocess(spec, policy.threads) : loadScene(spec);
        out.note = "--no-cache";
        return out;
    }
    std::filesystem::path dir = policy.dir.empty() ? defaultSceneCacheDir() : policy.dir;
    if (dir.empty()) {
        out.note = "no cache directory: none of TESSERA_CACHE_DIR, XDG_CACHE_HOME and HOME is set";
        spdlog::warn("{}; continuing without a cache", out.note);
        out.scene = loadAndPreprocess(spec, policy.threads);
        return out;
    }

    uint64_t hash = sceneInputHash(spec);
    std::filesystem::path path = sceneCachePath(dir, hash);
    SceneCacheRead read = policy.map_geometry ? mapSceneCache(path, hash) : readSceneCache(path, hash);
    if (read.ok()) {
        out.scene = std::move(read.scene);
        out.mapped = std::move(read.mapped);
        out.scene.name = spec.text;  // the cache may have been built from a copy elsewhere
        out.origin = SceneOrigin::CacheUsed;
        out.cache = path;
        spdlog::info("using cache {} in {:.2f} s", path.string(), secondsSince(start));
        return out;
    }
    if (read.status != SceneCacheStatus::Missing) {
        out.note = read.error;
        spdlog::warn("{}; rebuilding it", read.error);
    }
    out.scene = loadAndPreprocess(spec, policy.threads);

    std::error_code ec;
    std::filesystem::create_directories(dir, ec);
    if (!std::filesystem::is_directory(dir)) {
        out.origin = SceneOrigin::Preprocessed;
        out.note = fmt::format("cache directory {}: cannot create it{}", dir.string(), ec ? " (" + ec.message() + ")" : "");
        spdlog::warn("{}; continuing without a cache", out.note);
        return out;
    }
    try {
        auto write_start = SteadyClock::now();
        uint64_t bytes = writeSceneCache(path, out.scene, spec.text, hash);
        out.origin = read.status == SceneCacheStatus::Missing ? SceneOrigin::CacheBuilt : SceneOrigin::CacheRebuilt;
        out.cache = path;
        spdlog::info("wrote cache {} ({:.1f} MiB) in {:.2f} s", path.string(), double(bytes) / (1 << 20), secondsSince(write_start));
    } catch (const InputError& e) {
        out.origin = SceneOrigin::Preprocessed;
        out.note = e.what();
        spdlog::warn("{}; continuing without a cache", e.what());
    }
    return out;
}

std::string describeOrigin(const PreparedScene& prepared)
{
    std::string path = prepared.cache.string();
    switch (prepared.origin) {
    case SceneOrigin::CacheNamed: return fmt::format("{} (named as the scene; built from {})", path, prepared.note);
    case SceneOrigin::CacheUsed: return fmt::format("{} (reused)", path);
    case SceneOrigin::CacheBuilt: return fmt::format("{} (built now)", path);
    case SceneOrigin::CacheRebuilt: return fmt::format("{} (rebuilt: {})", path, prepared.note);
    case SceneOrigin::Preprocessed: return fmt::format("none ({})", prepared.note.empty() ? "not cached" : prepared.note);
    }
    return "?";
}

}  // namespace tessera
