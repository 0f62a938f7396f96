#pragma once
// The preprocessed-scene cache: a scene (with its LOD arrays, when preprocessing filled them)
// as one versioned binary file that loads with a few large reads and no parsing.
//
// Layout (little-endian; every number is the host's own, and only little-endian hosts exist
// for Tessera):
//
//   [0, 128)            SceneCacheHeader: magic "TESSCACH", format version, header size,
//                       total size (the file's size, exactly), the input's content hash, the
//                       LOD preprocessing version, flags, the section table's place and
//                       checksum, the source spec's length, and last the header checksum
//   [128, ...)          the section table: kSceneCacheSectionCount SceneCacheSection entries
//                       (kind, element size, offset, size, element count, checksum)
//   then                the source spec (what the cache was built from), source_bytes long,
//                       covered by the table checksum
//   at 4096 * k         the sections, one per SceneCacheSectionKind, each at an offset that is a
//                       multiple of kSceneCacheAlign (so that a mapping of the file can be used
//                       in place, and copied page by page into the shared-memory scene block),
//                       in any order, never overlapping; every byte between them is zero
//
// Checksums are XXH3-64 (xxHash) of the bytes they cover: the header's covers the header
// before its own field, the table's covers the table and the source spec, each section's its
// bytes. A cache is a file from outside the program: the reader checks everything (magic,
// version, sizes against the file's size, each section's bounds, alignment, overlap, element
// size and count, every checksum, the zero padding, and then the scene's invariants: ranges,
// validateScene, validateLod) before it hands out a scene, and reports the first problem as
// one line naming the file. No partial scene is ever handed out.

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "scene/scene.h"
#include "util/mapped_file.h"

namespace tessera {

inline constexpr char kSceneCacheMagic[8] = {'T', 'E', 'S', 'S', 'C', 'A', 'C', 'H'};
inline constexpr uint32_t kSceneCacheVersion = 5;  // bump with any change to the layout below
inline constexpr uint64_t kSceneCacheAlign = 4096;
inline constexpr uint32_t kSceneCacheSectionCount = 9;
inline constexpr uint32_t kSceneCacheMaxSourceBytes = 2048;  // longer specs are stored cut short
inline constexpr const char* kSceneCacheExtension = ".tcache";

// The version of LOD preprocessing (lod/prepare_lod.h): part of every input hash, so that a
// new simplifier invalidates the caches of the old one. Bump with any change to prepareLod's
// or simplifyMesh's output. 2: simplify_mesh's lazy re-costing (5511e46). 3: each step's
// geometric error (lod/lod_error.h); 4: measured from sample points, not vertex motion; 5:
// far-field proxies (lod/far_field.h); 6: errors measured against the whole of full detail
// and over a vertex's whole fan; 7: corners collapse (flat-shaded boxes and bars simplify),
// distances to triangles in double, more sample points on slivers; 8: thin parts fold flat
// (a corner's vertex may take the opposite normal), each step's fold recorded.
inline constexpr uint32_t kLodPreprocessVersion = 8;

enum class SceneCacheSectionKind : uint32_t {
    Name = 1,            // char: Scene::name
    Vertices = 2,        // Vertex
    Indices = 3,         // uint32_t
    Meshes = 4,          // Mesh
    Objects = 5,         // Object
    CollapseTo = 6,      // uint32_t; empty without LOD, else parallel to vertices
    LodSteps = 7,        // LodStep; empty without LOD, else parallel to vertices
    HierarchyNodes = 8,  // HierarchyNode: the object hierarchy over all objects, one copy
    HierarchySlots = 9,  // uint32_t; empty exactly when hierarchy_nodes is
};

inline constexpr uint32_t kSceneCacheHasLod = 1u << 0;  // SceneCacheHeader::flags

struct SceneCacheHeader {
    char magic[8];
    uint32_t version;
    uint32_t header_bytes;      // sizeof(SceneCacheHeader)
    uint64_t total_bytes;       // the file's size
    uint64_t input_hash;        // sceneInputHash (source/scene_input_hash.h) of what it was built from
    uint32_t lod_version;       // kLodPreprocessVersion of the build that wrote it
    uint32_t flags;             // kSceneCacheHasLod
    uint64_t table_offset;      // = header_bytes
    uint32_t section_count;     // kSceneCacheSectionCount
    uint32_t section_entry_bytes;  // sizeof(SceneCacheSection)
    uint64_t table_checksum;    // over the table and the source spec after it
    uint32_t source_bytes;      // the source spec's length, at most kSceneCacheMaxSourceBytes
    uint32_t reserved0;
    uint64_t reserved[6];       // zero
    uint64_t header_checksum;   // over every byte before this field
};
static_assert(sizeof(SceneCacheHeader) == 128);

struct SceneCacheSection {
    uint32_t kind;           // SceneCacheSectionKind
    uint32_t element_bytes;  // sizeof the element type
    uint64_t offset;         // from the start of the file, a multiple of kSceneCacheAlign
    uint64_t bytes;          // = count * element_bytes
    uint64_t count;
    uint64_t checksum;       // over the section's bytes
    uint64_t reserved;       // zero
};
static_assert(sizeof(SceneCacheSection) == 48);

// The element types are stored as they lie in memory; a change of any is a format change.
static_assert(sizeof(Vertex) == 24 && sizeof(Mesh) == 56 && sizeof(Object) == 96 && sizeof(LodStep) == 16,
              "scene layout changed: bump kSceneCacheVersion");

// The checksum the format uses (XXH3-64), for tools and tests that patch a cache.
uint64_t sceneCacheChecksum(const void* data, size_t bytes);

// True if `path` is a regular file that begins with kSceneCacheMagic (what it is, whatever
// its name says). False for anything unreadable.
bool isSceneCacheFile(const std::filesystem::path& path);

// Writes `scene` as a cache at `path` atomically: into a temporary file beside it, fsync'd,
// then renamed over `path`, so that a crash never leaves a partial cache under that name.
// `source` is the spec it came from (stored for `tessera info`). Returns the bytes written.
// Throws InputError ("tessera-cache PATH: cannot write: REASON") when the file cannot be made.
uint64_t writeSceneCache(const std::filesystem::path& path, const Scene& scene, const std::string& source,
                         uint64_t input_hash);

// The bytes writeSceneCache writes, in memory (for tests and for shared memory).
std::vector<std::byte> encodeSceneCache(const Scene& scene, const std::string& source, uint64_t input_hash);

enum class SceneCacheStatus {
    Ok,
    Missing,     // no file (not a problem when a cache is looked up)
    Unreadable,  // the system would not let us read it
    NotACache,   // wrong magic
    Version,     // another format version
    Damaged,     // truncated, corrupt or inconsistent
    Stale,       // a valid cache of another input than the one expected
};

struct SceneCacheInfo {
    uint64_t input_hash = 0;
    uint32_t lod_version = 0;
    bool has_lod = false;
    uint64_t bytes = 0;
    std::string source;  // the spec it was built from
};

// The geometry and LOD arrays of a cache that was mapped rather than read (mapSceneCache):
// views into the file's pages, which the kernel reads as they are used and may drop again.
struct MappedGeometry {
    MappedFile file;
    std::span<const Vertex> vertices;
    std::span<const uint32_t> indices;
    std::span<const uint32_t> collapse_to;
    std::span<const LodStep> lod_steps;

    // `scene` (which holds none of these arrays) with them.
    SceneView view(const Scene& scene) const;
};

// The whole scene: `scene`, with `mapped`'s arrays where it holds them.
inline SceneView viewWith(const Scene& scene, const std::optional<MappedGeometry>& mapped)
{
    return mapped ? mapped->view(scene) : scene.view();
}

struct SceneCacheRead {
    SceneCacheStatus status = SceneCacheStatus::Missing;
    std::string error;  // one line, "tessera-cache FILE: problem", unless ok
    Scene scene;        // the whole scene when ok (less the mapped arrays), else empty
    std::optional<MappedGeometry> mapped;  // mapSceneCache: the arrays `scene` does not hold
    SceneCacheInfo info;

    bool ok() const { return status == SceneCacheStatus::Ok; }
    SceneView view() const { return viewWith(scene, mapped); }
};

// Reads and validates the cache at `path`. With `expected_input_hash`, a cache of any other
// input is `stale`. Never throws for anything the file contains (std::bad_alloc aside).
SceneCacheRead readSceneCache(const std::filesystem::path& path, std::optional<uint64_t> expected_input_hash = std::nullopt);

// The same, but the geometry and LOD arrays (most of a large cache) are mapped, not copied:
// checked in place, they are in `mapped`, and the pages read to check them are let go again.
// For copying a large cache into shared memory without holding it twice.
SceneCacheRead mapSceneCache(const std::filesystem::path& path, std::optional<uint64_t> expected_input_hash = std::nullopt);

// The same for a cache held in memory; `label` names it in errors.
SceneCacheRead decodeSceneCache(std::span<const std::byte> bytes, const std::string& label,
                                std::optional<uint64_t> expected_input_hash = std::nullopt);

// readSceneCache for a cache the user named: returns the scene or throws InputError with the
// reader's one line.
Scene loadSceneCache(const std::filesystem::path& path, SceneCacheInfo* info = nullptr);

}  // namespace tessera
