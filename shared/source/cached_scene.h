#pragma once
// Where preprocessed scenes are cached and when a cache is reused (cache/scene_cache.h holds
// the file format).
//
// A command that loads a scene asks prepareScene for it. A cache named as the scene is loaded
// as it is (a damaged one is an InputError). Otherwise the scene is preprocessed once per
// input: its cache lives in the cache directory under the input's content hash
// (source/scene_input_hash.h) and is
//   valid        loaded ("using cache ...")
//   missing      built: loaded from the source, preprocessed (LOD), written
//   damaged, stale or of another format version
//                reported in one warning line, rebuilt and overwritten; never trusted
// An unusable cache directory is a warning and the scene is preprocessed in memory.

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>

#include "cache/scene_cache.h"
#include "scene/scene.h"
#include "source/scene_spec.h"

namespace tessera {

struct SceneCachePolicy {
    bool enabled = true;            // false: preprocess in memory, read and write no cache
    bool preprocess = true;         // false (with enabled false): the scene as loaded
    std::filesystem::path dir;      // empty: defaultSceneCacheDir()
    uint32_t threads = 0;           // for preprocessing; 0: every core
    bool map_geometry = false;      // a cache found or named: map its geometry (mapSceneCache), not read it
};

enum class SceneOrigin {
    Preprocessed,  // loaded and preprocessed in memory, no cache involved
    CacheNamed,    // the scene named was a cache
    CacheUsed,     // a valid cache of the input was found
    CacheBuilt,    // no cache was found; one was written
    CacheRebuilt,  // the cache was damaged or stale; it was written anew
};

struct PreparedScene {
    Scene scene;                    // less its geometry and LOD arrays when `mapped` holds them
    std::optional<MappedGeometry> mapped;
    SceneOrigin origin = SceneOrigin::Preprocessed;
    std::filesystem::path cache;  // the cache read or written; empty if none
    std::string note;             // why no cache was written, why one was rebuilt, or what a
                                  // cache named as the scene was built from

    SceneView view() const { return viewWith(scene, mapped); }
};

// $TESSERA_CACHE_DIR, else $XDG_CACHE_HOME/tessera (when absolute), else $HOME/.cache/tessera;
// empty when none of them is set.
std::filesystem::path defaultSceneCacheDir();

// The cache file of the input with `input_hash` in `dir`.
std::filesystem::path sceneCachePath(const std::filesystem::path& dir, uint64_t input_hash);

// Preprocessing in memory (what a cache stores): prepareLod (lod/prepare_lod.h), on `threads`
// threads (0: every core). A scene that has LOD arrays already is left alone; one that
// prepareLod refuses is left without LOD, with a warning.
void preprocessScene(Scene& scene, uint32_t threads);

// The scene `spec` names, preprocessed, from or into the cache as `policy` says. Throws
// InputError for a bad source file or a damaged cache named as the scene.
PreparedScene prepareScene(const SceneSpec& spec, const SceneCachePolicy& policy);

// One line for `tessera info`: "cache /path (reused)", "none (--no-cache)", ...
std::string describeOrigin(const PreparedScene& prepared);

}  // namespace tessera
