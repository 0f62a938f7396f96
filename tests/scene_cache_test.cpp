// The preprocessed-scene cache: its file format, corruption of every kind, input hashing, the
// automatic build-or-reuse path, and the tessera executable with a cache named as the scene.
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "source/cached_scene.h"
#include "cache/scene_cache.h"
#include "loaders/gltf_writer.h"
#include "source/scene_input_hash.h"
#include "source/scene_source.h"
#include "tessera_process.h"
#include "test_scenes.h"
#include "util/error.h"

namespace tessera {
namespace {

// Fills the LOD arrays as preprocessing would lay them out (not as it would choose them):
// every vertex collapses into the one before it, the coarsest LOD is vertex 0, and the LOD
// with vNum vertices draws a share of the triangles that grows with vNum.
void addSyntheticLod(Scene& scene)
{
    scene.collapse_to.assign(scene.vertices.size(), 0);
    scene.lod_steps.assign(scene.vertices.size(), LodStep{});
    for (Mesh& m : scene.meshes) {
        m.min_vertex_count = 1;
        for (uint32_t v = 0; v < m.vertex_count; ++v) {
            scene.collapse_to[m.first_vertex + v] = v == 0 ? 0 : v - 1;
            uint32_t triangles = uint32_t(uint64_t(m.triangleCount()) * (v + 1) / m.vertex_count);
            uint32_t referenced = 0;
            for (uint32_t i = 0; i < triangles * 3; ++i) referenced = std::max(referenced, scene.indices[m.first_index + i] + 1);
            scene.lod_steps[m.first_vertex + v] = LodStep{triangles, referenced};
        }
    }
}

Scene tinyScene(bool lod)
{
    Scene scene = test::threeQuadInstances();
    scene.name = "three quads";
    if (lod) addSyntheticLod(scene);
    scene.buildHierarchy();
    return scene;
}

template <typename T>
void expectSameBytes(std::span<const T> a, std::span<const T> b, const char* what)
{
    ASSERT_EQ(a.size(), b.size()) << what;
    if (!a.empty()) {  // memcmp takes no null pointer, even for no bytes
        EXPECT_EQ(std::memcmp(a.data(), b.data(), a.size_bytes()), 0) << what;
    }
}

void expectBitExact(const SceneView& a, const SceneView& b)
{
    expectSameBytes(a.vertices, b.vertices, "vertices");
    expectSameBytes(a.indices, b.indices, "indices");
    expectSameBytes(a.meshes, b.meshes, "meshes");
    expectSameBytes(a.objects, b.objects, "objects");
    expectSameBytes(a.collapse_to, b.collapse_to, "collapse_to");
    expectSameBytes(a.lod_steps, b.lod_steps, "lod_steps");
    expectSameBytes(a.hierarchy.nodes, b.hierarchy.nodes, "hierarchy nodes");
    expectSameBytes(a.hierarchy.slots, b.hierarchy.slots, "hierarchy slots");
    expectSameBytes(a.hierarchy.copy_offsets, b.hierarchy.copy_offsets, "copy offsets");
    if (!a.hierarchy.nodes.empty()) {
        EXPECT_EQ(a.hierarchy.block_objects, b.hierarchy.block_objects);
    }
}

void expectBitExact(const Scene& a, const Scene& b)
{
    EXPECT_EQ(a.name, b.name);
    expectBitExact(a.view(), b.view());
}

// A cache in memory that tests take apart: header and table fields are patched through copies
// and sealed again (checksums recomputed), to reach the checks behind the checksums.
struct CacheBytes {
    std::vector<std::byte> bytes;

    SceneCacheHeader header() const
    {
        SceneCacheHeader h;
        std::memcpy(&h, bytes.data(), sizeof h);
        return h;
    }
    void setHeader(const SceneCacheHeader& h) { std::memcpy(bytes.data(), &h, sizeof h); }
    size_t entryOffset(size_t i) const { return sizeof(SceneCacheHeader) + i * sizeof(SceneCacheSection); }
    size_t indexOf(SceneCacheSectionKind kind) const
    {
        for (size_t i = 0; i < kSceneCacheSectionCount; ++i)
            if (entry(i).kind == uint32_t(kind)) return i;
        ADD_FAILURE() << "no section of kind " << uint32_t(kind);
        return 0;
    }
    SceneCacheSection entry(size_t i) const
    {
        SceneCacheSection s;
        std::memcpy(&s, bytes.data() + entryOffset(i), sizeof s);
        return s;
    }
    SceneCacheSection section(SceneCacheSectionKind kind) const { return entry(indexOf(kind)); }
    void setSection(SceneCacheSectionKind kind, const SceneCacheSection& s)
    {
        std::memcpy(bytes.data() + entryOffset(indexOf(kind)), &s, sizeof s);
    }
    template <typename T>
    T element(SceneCacheSectionKind kind, size_t i) const
    {
        T value;
        std::memcpy(&value, bytes.data() + section(kind).offset + i * sizeof(T), sizeof value);
        return value;
    }
    // Replaces element i of a section and its checksum.
    template <typename T>
    void setElement(SceneCacheSectionKind kind, size_t i, const T& value)
    {
        SceneCacheSection s = section(kind);
        std::memcpy(bytes.data() + s.offset + i * sizeof(T), &value, sizeof value);
        s.checksum = sceneCacheChecksum(bytes.data() + s.offset, s.bytes);
        setSection(kind, s);
        seal();
    }
    void seal()
    {
        SceneCacheHeader h = header();
        // A patched count may claim more than there is; the reader must refuse it before it
        // looks at the table's checksum, so any value does here.
        size_t table = std::min<size_t>(size_t(h.section_count) * sizeof(SceneCacheSection) + h.source_bytes,
                                        bytes.size() - sizeof(SceneCacheHeader));
        h.table_checksum = sceneCacheChecksum(bytes.data() + sizeof(SceneCacheHeader), table);
        h.header_checksum = sceneCacheChecksum(&h, offsetof(SceneCacheHeader, header_checksum));
        setHeader(h);
    }
    SceneCacheRead decode(std::optional<uint64_t> expected = std::nullopt) const { return decodeSceneCache(bytes, "x.tcache", expected); }
};

CacheBytes encodeTiny(bool lod) { return CacheBytes{encodeSceneCache(tinyScene(lod), "tiny", 42)}; }

// The reader refused the cache, with one line naming it.
void expectRejected(const SceneCacheRead& read, const std::string& must_contain = "")
{
    EXPECT_FALSE(read.ok());
    EXPECT_TRUE(read.scene.vertices.empty() && read.scene.objects.empty()) << "a refused cache handed out a partial scene";
    EXPECT_TRUE(read.error.starts_with("tessera-cache x.tcache: ")) << read.error;
    EXPECT_EQ(read.error.find('\n'), std::string::npos) << read.error;
    if (!must_contain.empty()) {
        EXPECT_NE(read.error.find(must_contain), std::string::npos) << read.error;
    }
}

std::vector<std::byte> readBytes(const std::filesystem::path& path)
{
    std::ifstream in(path, std::ios::binary);
    std::vector<char> chars{std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
    std::vector<std::byte> out(chars.size());
    std::memcpy(out.data(), chars.data(), chars.size());
    return out;
}

void writeBytes(const std::filesystem::path& path, std::span<const std::byte> bytes)
{
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
}

void flipByte(const std::filesystem::path& path, uint64_t offset)
{
    std::vector<std::byte> bytes = readBytes(path);
    bytes.at(offset) ^= std::byte{0x10};
    writeBytes(path, bytes);
}

// ---- the format ------------------------------------------------------------------------------

TEST(SceneCacheFormat, RoundTripIsBitExactWithoutLod)
{
    Scene scene = test::randomScene(40, 7);
    scene.name = "random forty";
    SceneCacheRead read = decodeSceneCache(encodeSceneCache(scene, "random:40", 0x1234), "x.tcache");
    ASSERT_TRUE(read.ok()) << read.error;
    expectBitExact(scene, read.scene);
    EXPECT_FALSE(read.info.has_lod);
    EXPECT_EQ(read.info.source, "random:40");
    EXPECT_EQ(read.info.input_hash, 0x1234u);
}

TEST(SceneCacheFormat, RoundTripIsBitExactWithLod)
{
    Scene scene = test::randomScene(40, 8);
    addSyntheticLod(scene);
    scene.buildHierarchy();
    ASSERT_GT(scene.hierarchy.nodes.size(), 1u);
    SceneCacheRead read = decodeSceneCache(encodeSceneCache(scene, "random:40", 1), "x.tcache");
    ASSERT_TRUE(read.ok()) << read.error;
    expectBitExact(scene, read.scene);
    EXPECT_TRUE(read.info.has_lod);
    EXPECT_EQ(read.info.lod_version, kLodPreprocessVersion);
}

TEST(SceneCacheFormat, FileRoundTripWritesTheEncodedBytesAndLeavesNoTemporaryFile)
{
    ScopedTempDir dir("cache-file");
    Scene scene = test::randomScene(10, 3);
    addSyntheticLod(scene);
    uint64_t bytes = writeSceneCache(dir / "s.tcache", scene, "random:10", 99);
    EXPECT_EQ(bytes, std::filesystem::file_size(dir / "s.tcache"));
    EXPECT_EQ(readBytes(dir / "s.tcache"), encodeSceneCache(scene, "random:10", 99));
    SceneCacheRead read = readSceneCache(dir / "s.tcache", 99);
    ASSERT_TRUE(read.ok()) << read.error;
    expectBitExact(scene, read.scene);
    // Written again over itself: still one file.
    writeSceneCache(dir / "s.tcache", scene, "random:10", 99);
    EXPECT_EQ(std::distance(std::filesystem::directory_iterator(dir.path()), std::filesystem::directory_iterator()), 1);
}

TEST(SceneCacheFormat, AFailedWriteIsOneLineAndLeavesTheOldCacheAlone)
{
    ScopedTempDir dir("cache-write-fail");
    try {
        writeSceneCache(dir / "missing" / "s.tcache", tinyScene(false), "tiny", 1);
        ADD_FAILURE() << "wrote into a directory that does not exist";
    } catch (const InputError& e) {
        std::string what = e.what();
        EXPECT_TRUE(what.starts_with("tessera-cache " + (dir / "missing" / "s.tcache").string() + ": cannot write: ")) << what;
        EXPECT_EQ(what.find('\n'), std::string::npos);
    }
    // A cache that cannot be replaced (the name is a directory now) stays what it was, and no
    // temporary file is left beside it.
    std::filesystem::create_directory(dir / "s.tcache");
    EXPECT_THROW(writeSceneCache(dir / "s.tcache", tinyScene(false), "tiny", 1), InputError);
    EXPECT_TRUE(std::filesystem::is_directory(dir / "s.tcache"));
    EXPECT_EQ(std::distance(std::filesystem::directory_iterator(dir.path()), std::filesystem::directory_iterator()), 1);
}

TEST(SceneCacheFormat, AMappedCacheShowsTheSceneItWouldRead)
{
    ScopedTempDir dir("cache-mapped");
    Scene scene = test::randomScene(60, 9);
    addSyntheticLod(scene);
    scene.buildHierarchy();
    writeSceneCache(dir / "m.tcache", scene, "random:60", 7);
    SceneCacheRead read = readSceneCache(dir / "m.tcache", 7);
    SceneCacheRead mapped = mapSceneCache(dir / "m.tcache", 7);
    ASSERT_TRUE(read.ok()) << read.error;
    ASSERT_TRUE(mapped.ok()) << mapped.error;
    ASSERT_TRUE(mapped.mapped.has_value());
    // The geometry is not copied: the Scene holds the rest, the views the arrays.
    EXPECT_TRUE(mapped.scene.vertices.empty() && mapped.scene.indices.empty() && mapped.scene.lod_steps.empty());
    SceneView b = mapped.view();
    expectBitExact(read.view(), b);
    EXPECT_EQ(mapped.scene.name, read.scene.name);
    // Moved, it still shows the same pages.
    SceneCacheRead moved = std::move(mapped);
    EXPECT_EQ(moved.view().vertices.data(), b.vertices.data());
    EXPECT_EQ(mapSceneCache(dir / "m.tcache", 8).status, SceneCacheStatus::Stale);
    EXPECT_EQ(mapSceneCache(dir / "none.tcache").status, SceneCacheStatus::Missing);
    EXPECT_EQ(mapSceneCache(dir.path()).status, SceneCacheStatus::Unreadable);
}

TEST(SceneCacheFormat, SectionsArePageAlignedAndTheHeaderDescribesTheFile)
{
    CacheBytes c = encodeTiny(true);
    SceneCacheHeader h = c.header();
    EXPECT_EQ(std::memcmp(h.magic, kSceneCacheMagic, 8), 0);
    EXPECT_EQ(h.version, kSceneCacheVersion);
    EXPECT_EQ(h.total_bytes, c.bytes.size());
    EXPECT_EQ(h.input_hash, 42u);
    EXPECT_EQ(h.flags, kSceneCacheHasLod);
    for (size_t i = 0; i < kSceneCacheSectionCount; ++i) {
        SceneCacheSection s = c.entry(i);
        EXPECT_EQ(s.offset % kSceneCacheAlign, 0u) << s.kind;
        EXPECT_LE(s.offset + s.bytes, c.bytes.size()) << s.kind;
        EXPECT_EQ(s.bytes, s.count * s.element_bytes) << s.kind;
    }
    EXPECT_EQ(c.section(SceneCacheSectionKind::Vertices).count, 4u);
    EXPECT_EQ(c.section(SceneCacheSectionKind::Objects).count, 3u);
}

TEST(SceneCacheFormat, RecognisedByMagicNotByName)
{
    ScopedTempDir dir("cache-magic");
    writeSceneCache(dir / "scene.bin", tinyScene(false), "tiny", 1);
    EXPECT_TRUE(isSceneCacheFile(dir / "scene.bin"));
    EXPECT_EQ(parseSceneSpec((dir / "scene.bin").string()).format, SceneFormat::Cache);
    Scene loaded = loadScene((dir / "scene.bin").string());
    EXPECT_EQ(loaded.objects.size(), 3u);
    std::ofstream(dir / "fake.tcache") << "ply\nformat ascii 1.0\n";
    EXPECT_FALSE(isSceneCacheFile(dir / "fake.tcache"));
    try {
        loadScene((dir / "fake.tcache").string());
        ADD_FAILURE() << "a .tcache without the magic loaded";
    } catch (const InputError& e) {
        EXPECT_NE(std::string(e.what()).find("wrong magic"), std::string::npos) << e.what();
    }
}

// ---- corruption ------------------------------------------------------------------------------

TEST(SceneCacheCorruption, EveryTruncationIsDetected)
{
    for (bool lod : {false, true}) {
        CacheBytes c = encodeTiny(lod);
        for (size_t length = 0; length < c.bytes.size(); ++length) {
            SceneCacheRead read = decodeSceneCache(std::span(c.bytes).first(length), "x.tcache");
            expectRejected(read);
            EXPECT_TRUE(read.status == SceneCacheStatus::Damaged || (length == 0 && read.status == SceneCacheStatus::NotACache))
                << length << ": " << read.error;
            if (::testing::Test::HasFailure()) return;
        }
    }
}

TEST(SceneCacheCorruption, EveryTruncationOfALargerCacheIsDetected)
{
    Scene scene = test::randomScene(60, 4);
    addSyntheticLod(scene);
    CacheBytes c{encodeSceneCache(scene, "random", 1)};
    // Dense near the start and around every section boundary, sparse in between.
    for (size_t length = 0; length < c.bytes.size(); length += length < 8192 ? 1 : 61) {
        expectRejected(decodeSceneCache(std::span(c.bytes).first(length), "x.tcache"));
        if (::testing::Test::HasFailure()) return;
    }
    for (size_t i = 0; i < kSceneCacheSectionCount; ++i) {
        SceneCacheSection s = c.entry(i);
        for (uint64_t end : {s.offset, s.offset + s.bytes})
            for (uint64_t length = end > 8 ? end - 8 : 0; length < std::min<uint64_t>(end + 8, c.bytes.size()); ++length)
                expectRejected(decodeSceneCache(std::span(c.bytes).first(size_t(length)), "x.tcache"));
    }
}

TEST(SceneCacheCorruption, EveryFlippedBitOfTheHeaderAndTableIsDetected)
{
    CacheBytes c = encodeTiny(true);
    SceneCacheHeader h = c.header();
    size_t metadata = sizeof(SceneCacheHeader) + kSceneCacheSectionCount * sizeof(SceneCacheSection) + h.source_bytes;
    for (size_t at = 0; at < metadata; ++at) {
        for (int bit = 0; bit < 8; ++bit) {
            CacheBytes damaged = c;
            damaged.bytes[at] ^= std::byte(1u << bit);
            SceneCacheRead read = damaged.decode();
            expectRejected(read);
            if (::testing::Test::HasFailure()) {
                ADD_FAILURE() << "byte " << at << " bit " << bit;
                return;
            }
        }
    }
}

TEST(SceneCacheCorruption, EveryFlippedBitOfEverySectionIsDetectedAndNamed)
{
    CacheBytes c = encodeTiny(true);
    const char* names[] = {"", "name", "vertices", "indices", "meshes", "objects", "collapse_to", "lod_steps", "hierarchy_nodes", "hierarchy_slots"};
    for (size_t i = 0; i < kSceneCacheSectionCount; ++i) {
        SceneCacheSection s = c.entry(i);
        ASSERT_GT(s.bytes, 0u) << names[s.kind];
        std::string expected = fmt::format("section '{}' checksum mismatch (file damaged)", names[s.kind]);
        for (uint64_t at = s.offset; at < s.offset + s.bytes; ++at) {
            for (int bit = 0; bit < 8; ++bit) {
                CacheBytes damaged = c;
                damaged.bytes[at] ^= std::byte(1u << bit);
                expectRejected(damaged.decode(), expected);
                if (::testing::Test::HasFailure()) return;
            }
        }
    }
}

TEST(SceneCacheCorruption, AFlippedBitInThePaddingIsDetected)
{
    CacheBytes c = encodeTiny(false);
    std::vector<bool> in_use(c.bytes.size(), false);
    SceneCacheHeader h = c.header();
    std::fill_n(in_use.begin(), sizeof h + kSceneCacheSectionCount * sizeof(SceneCacheSection) + h.source_bytes, true);
    for (size_t i = 0; i < kSceneCacheSectionCount; ++i) {
        SceneCacheSection s = c.entry(i);
        std::fill_n(in_use.begin() + std::ptrdiff_t(s.offset), s.bytes, true);
    }
    size_t checked = 0;
    for (size_t at = 0; at < c.bytes.size(); ++at) {
        if (in_use[at]) continue;
        CacheBytes damaged = c;
        damaged.bytes[at] ^= std::byte(1u << (at % 8));
        expectRejected(damaged.decode(), "padding");
        ++checked;
        if (::testing::Test::HasFailure()) return;
    }
    EXPECT_GT(checked, 20000u);
}

TEST(SceneCacheCorruption, WrongMagicIsNotACache)
{
    CacheBytes c = encodeTiny(false);
    c.bytes[3] = std::byte{'X'};
    SceneCacheRead read = c.decode();
    expectRejected(read, "wrong magic");
    EXPECT_EQ(read.status, SceneCacheStatus::NotACache);
    expectRejected(decodeSceneCache(std::as_bytes(std::span("glTF\2\0\0\0", 8)), "x.tcache"), "wrong magic");
}

TEST(SceneCacheCorruption, AnotherFormatVersionIsReportedAsSuch)
{
    CacheBytes c = encodeTiny(false);
    SceneCacheHeader h = c.header();
    h.version = kSceneCacheVersion + 1;
    c.setHeader(h);
    c.seal();
    SceneCacheRead read = c.decode();
    expectRejected(read, fmt::format("version {}", kSceneCacheVersion + 1));
    EXPECT_EQ(read.status, SceneCacheStatus::Version);
}

TEST(SceneCacheCorruption, AStaleInputHashIsReportedBeforeTheSectionsAreRead)
{
    CacheBytes c = encodeTiny(false);
    EXPECT_TRUE(c.decode(42).ok());
    SceneCacheRead read = c.decode(43);
    expectRejected(read, "stale");
    EXPECT_EQ(read.status, SceneCacheStatus::Stale);
    // Stale is found from the header alone: damage further on does not change the verdict.
    CacheBytes damaged = c;
    damaged.bytes.back() ^= std::byte{1};
    EXPECT_EQ(damaged.decode(43).status, SceneCacheStatus::Stale);
}

TEST(SceneCacheCorruption, SealedHeaderLiesAreCaught)
{
    CacheBytes c = encodeTiny(false);
    auto withHeader = [&](auto patch, const std::string& expected) {
        CacheBytes d = c;
        SceneCacheHeader h = d.header();
        patch(h);
        d.setHeader(h);
        d.seal();
        expectRejected(d.decode(), expected);
    };
    withHeader([](SceneCacheHeader& h) { h.total_bytes += 4096; }, "truncated");
    withHeader([](SceneCacheHeader& h) { h.total_bytes -= 1; }, "trailing data");
    withHeader([](SceneCacheHeader& h) { h.section_count = 6; }, "section table");
    withHeader([](SceneCacheHeader& h) { h.section_entry_bytes = 40; }, "section table");
    withHeader([](SceneCacheHeader& h) { h.header_bytes = 256; }, "header size");
    withHeader([](SceneCacheHeader& h) { h.flags |= 0x80; }, "flags");
    withHeader([](SceneCacheHeader& h) { h.flags |= kSceneCacheHasLod; }, "LOD arrays");
    withHeader([](SceneCacheHeader& h) { h.source_bytes = 1u << 20; }, "source spec");
    withHeader([](SceneCacheHeader& h) { h.reserved[2] = 1; }, "reserved");
    CacheBytes appended = c;
    appended.bytes.push_back(std::byte{0});
    expectRejected(appended.decode(), "trailing data");
}

TEST(SceneCacheCorruption, OverlappingMisalignedAndOutOfBoundsSectionsAreCaught)
{
    using K = SceneCacheSectionKind;
    CacheBytes c = encodeTiny(true);
    auto withSection = [&](K kind, auto patch, const std::string& expected) {
        CacheBytes d = c;
        SceneCacheSection s = d.section(kind);
        patch(s, d);
        d.setSection(kind, s);
        d.seal();
        expectRejected(d.decode(), expected);
    };
    withSection(K::Vertices, [](SceneCacheSection& s, CacheBytes&) { s.offset += 4; }, "not 4096-byte aligned");
    withSection(K::Indices, [](SceneCacheSection& s, CacheBytes& d) { s.offset = d.section(K::Vertices).offset; }, "overlap");
    withSection(K::Meshes, [](SceneCacheSection& s, CacheBytes&) { s.offset = 0; }, "overlaps the header");
    withSection(K::LodSteps, [](SceneCacheSection& s, CacheBytes& d) { s.offset = (d.bytes.size() / 4096 + 2) * 4096; }, "past the end");
    withSection(K::Objects, [](SceneCacheSection& s, CacheBytes&) { s.offset = ~uint64_t{0} & ~(kSceneCacheAlign - 1); }, "past the end");
    withSection(K::Vertices, [](SceneCacheSection& s, CacheBytes&) { s.element_bytes = 16; }, "16-byte elements");
    withSection(K::Indices, [](SceneCacheSection& s, CacheBytes&) { s.kind = uint32_t(K::Vertices); }, "appears twice");
    withSection(K::Indices, [](SceneCacheSection& s, CacheBytes&) { s.kind = 99; }, "unknown section kind 99");
    withSection(K::Indices, [](SceneCacheSection& s, CacheBytes&) { s.reserved = 5; }, "reserved");
    // Absurd counts: the sizes that go with them cannot fit, or do not multiply out.
    withSection(K::Vertices, [](SceneCacheSection& s, CacheBytes&) { s.count = uint64_t{1} << 58; s.bytes = s.count * 24; }, "past the end");
    withSection(K::Vertices, [](SceneCacheSection& s, CacheBytes&) { s.count = uint64_t{1} << 62; }, "elements");
    withSection(K::CollapseTo, [](SceneCacheSection& s, CacheBytes&) { s.count -= 1; s.bytes -= 4; }, "LOD arrays");
    withSection(K::Name, [](SceneCacheSection& s, CacheBytes&) { s.count = s.bytes = 1u << 20; }, "past the end");
}

TEST(SceneCacheCorruption, SealedSceneLiesAreCaughtByTheSceneChecks)
{
    using K = SceneCacheSectionKind;
    CacheBytes c = encodeTiny(true);
    {
        CacheBytes d = c;
        d.setElement<uint32_t>(K::Indices, 2, 1000);
        expectRejected(d.decode(), "index 2 is 1000");
    }
    {
        CacheBytes d = c;
        Mesh m = d.element<Mesh>(K::Meshes, 0);
        m.first_vertex = ~uint64_t{0} - 1;  // first_vertex + vertex_count wraps around
        d.setElement(K::Meshes, 0, m);
        expectRejected(d.decode(), "outside the geometry arrays");
    }
    {
        CacheBytes d = c;
        Mesh m = d.element<Mesh>(K::Meshes, 0);
        m.index_count = 5;
        d.setElement(K::Meshes, 0, m);
        expectRejected(d.decode(), "whole triangle");
    }
    {
        CacheBytes d = c;
        Object o = d.element<Object>(K::Objects, 1);
        o.mesh = 7;
        d.setElement(K::Objects, 1, o);
        expectRejected(d.decode(), "missing mesh 7");
    }
    {
        CacheBytes d = c;
        Vertex v = d.element<Vertex>(K::Vertices, 3);
        v.position.y = std::numeric_limits<float>::quiet_NaN();
        d.setElement(K::Vertices, 3, v);
        expectRejected(d.decode(), "NaN");
    }
    {
        CacheBytes d = c;
        d.setElement<uint32_t>(K::CollapseTo, 2, 3);  // upwards: remapping would never end
        expectRejected(d.decode(), "vertex 2 collapses into 3");
    }
    {
        CacheBytes d = c;
        HierarchyNode root = d.element<HierarchyNode>(K::HierarchyNodes, 0);
        root.bounds.max.x -= 0.5f;  // no longer holds every object
        d.setElement(K::HierarchyNodes, 0, root);
        expectRejected(d.decode(), "does not contain object");
    }
    {
        CacheBytes d = c;
        d.setElement<uint32_t>(K::HierarchySlots, 1, 0);  // object 0 twice, object 1 nowhere
        expectRejected(d.decode(), "out of order, twice or out of range");
    }
    {
        CacheBytes d = c;
        d.setElement(K::LodSteps, 1, LodStep{3, 4});  // more triangles than the mesh's 2
        expectRejected(d.decode(), "draws 3 triangles");
    }
    {
        CacheBytes d = c;
        LodStep step = d.element<LodStep>(K::LodSteps, 1);
        step.fold = std::numeric_limits<float>::quiet_NaN();
        d.setElement(K::LodSteps, 1, step);
        expectRejected(d.decode(), "has fold nan");
    }
    {
        CacheBytes d = c;
        Mesh m = d.element<Mesh>(K::Meshes, 0);
        m.min_vertex_count = 5;
        d.setElement(K::Meshes, 0, m);
        expectRejected(d.decode(), "min_vertex_count 5 outside");
    }
}

TEST(SceneCacheCorruption, AMappedCacheIsRefusedAsAReadOneIs)
{
    // The same file, damaged anywhere, truncated anywhere: mapping it refuses it with the
    // reader's own line, and hands out nothing.
    ScopedTempDir dir("cache-mapped-damage");
    const CacheBytes c = encodeTiny(true);
    auto path = dir / "x.tcache";
    auto expectSame = [&](std::span<const std::byte> bytes, const std::string& what) {
        writeBytes(path, bytes);
        SceneCacheRead read = readSceneCache(path), mapped = mapSceneCache(path);
        EXPECT_FALSE(read.ok()) << what;
        EXPECT_EQ(mapped.status, read.status) << what;
        EXPECT_EQ(mapped.error, read.error) << what;
        EXPECT_FALSE(mapped.mapped.has_value()) << what;
        EXPECT_TRUE(mapped.scene.objects.empty()) << what;
    };
    for (size_t i = 0; i < kSceneCacheSectionCount; ++i) {
        SceneCacheSection s = c.entry(i);
        for (uint64_t at = s.offset; at < s.offset + s.bytes; at += 7) {
            CacheBytes damaged = c;
            damaged.bytes[at] ^= std::byte{0x04};
            expectSame(damaged.bytes, fmt::format("byte {} of section {}", at, s.kind));
            if (::testing::Test::HasFailure()) return;
        }
    }
    for (size_t length = 0; length < c.bytes.size(); length += 509) {
        expectSame(std::span(c.bytes).first(length), fmt::format("cut at {}", length));
        if (::testing::Test::HasFailure()) return;
    }
}

TEST(SceneCacheCorruption, ADamagedFileIsRefusedWithItsPath)
{
    ScopedTempDir dir("cache-damaged");
    auto path = dir / "d.tcache";
    writeSceneCache(path, tinyScene(true), "tiny", 5);
    SceneCacheSection vertices = CacheBytes{readBytes(path)}.section(SceneCacheSectionKind::Vertices);
    flipByte(path, vertices.offset + 5);
    SceneCacheRead read = readSceneCache(path);
    EXPECT_FALSE(read.ok());
    EXPECT_EQ(read.error, "tessera-cache " + path.string() + ": section 'vertices' checksum mismatch (file damaged)");
    EXPECT_THROW(loadSceneCache(path), InputError);
    std::filesystem::resize_file(path, 5000);
    EXPECT_NE(readSceneCache(path).error.find("truncated"), std::string::npos);
    EXPECT_EQ(readSceneCache(dir / "none.tcache").status, SceneCacheStatus::Missing);
    EXPECT_EQ(readSceneCache(dir.path()).status, SceneCacheStatus::Unreadable);
}

// ---- input hashing ---------------------------------------------------------------------------

TEST(SceneInputHash, APlantIsHashedByItsCanonicalSpec)
{
    EXPECT_EQ(sceneInputHash(parseSceneSpec("plant:1M")), sceneInputHash(parseSceneSpec("plant:1000000")));
    EXPECT_EQ(sceneInputHash(parseSceneSpec("plant:1M")), sceneInputHash(parseSceneSpec("plant:1M:1")));
    EXPECT_NE(sceneInputHash(parseSceneSpec("plant:1M")), sceneInputHash(parseSceneSpec("plant:1M:2")));
    EXPECT_NE(sceneInputHash(parseSceneSpec("plant:1M")), sceneInputHash(parseSceneSpec("plant:2M")));
    EXPECT_THROW(sceneInputHash(parseSceneSpec("plant:lots")), InputError);
    EXPECT_THROW(sceneInputHash(parseSceneSpec("/nonexistent/scene.glb")), InputError);
}

TEST(SceneInputHash, AFileIsHashedByItsBytesAndAGltfByItsExternalBuffersToo)
{
    ScopedTempDir dir("cache-hash");
    Scene scene = tinyScene(false);
    writeGltf(scene.view(), dir / "a.gltf");
    ASSERT_TRUE(std::filesystem::exists(dir / "a.bin"));
    uint64_t before = sceneInputHash(parseSceneSpec((dir / "a.gltf").string()));
    EXPECT_EQ(before, sceneInputHash(parseSceneSpec((dir / "a.gltf").string())));
    // The same bytes elsewhere are the same input.
    std::filesystem::create_directory(dir / "copy");
    std::filesystem::copy_file(dir / "a.gltf", dir / "copy" / "a.gltf");
    std::filesystem::copy_file(dir / "a.bin", dir / "copy" / "a.bin");
    EXPECT_EQ(before, sceneInputHash(parseSceneSpec((dir / "copy" / "a.gltf").string())));
    flipByte(dir / "a.bin", 10);
    EXPECT_NE(before, sceneInputHash(parseSceneSpec((dir / "a.gltf").string())));
    flipByte(dir / "a.bin", 10);
    EXPECT_EQ(before, sceneInputHash(parseSceneSpec((dir / "a.gltf").string())));
    std::ofstream(dir / "a.gltf", std::ios::app) << " ";
    EXPECT_NE(before, sceneInputHash(parseSceneSpec((dir / "a.gltf").string())));
}

// ---- where caches live, and when they are reused -----------------------------------------------

class ScopedEnv {
public:
    ScopedEnv(const char* name, const char* value) : name_(name)
    {
        if (const char* old = std::getenv(name)) old_ = old;
        if (value) setenv(name, value, 1);
        else unsetenv(name);
    }
    ~ScopedEnv()
    {
        if (old_) setenv(name_, old_->c_str(), 1);
        else unsetenv(name_);
    }
    ScopedEnv(const ScopedEnv&) = delete;
    ScopedEnv& operator=(const ScopedEnv&) = delete;

private:
    const char* name_;
    std::optional<std::string> old_;
};

TEST(SceneCacheDir, EnvironmentDecidesInOrder)
{
    {
        ScopedEnv a("TESSERA_CACHE_DIR", "/t/cache"), b("XDG_CACHE_HOME", "/x"), c("HOME", "/h");
        EXPECT_EQ(defaultSceneCacheDir(), "/t/cache");
    }
    {
        ScopedEnv a("TESSERA_CACHE_DIR", nullptr), b("XDG_CACHE_HOME", "/x"), c("HOME", "/h");
        EXPECT_EQ(defaultSceneCacheDir(), "/x/tessera");
    }
    {
        ScopedEnv a("TESSERA_CACHE_DIR", nullptr), b("XDG_CACHE_HOME", "relative"), c("HOME", "/h");
        EXPECT_EQ(defaultSceneCacheDir(), "/h/.cache/tessera");
    }
    {
        ScopedEnv a("TESSERA_CACHE_DIR", nullptr), b("XDG_CACHE_HOME", nullptr), c("HOME", nullptr);
        EXPECT_TRUE(defaultSceneCacheDir().empty());
    }
    EXPECT_EQ(sceneCachePath("/c", 0xabc), "/c/0000000000000abc.tcache");
}

SceneCachePolicy policyIn(const std::filesystem::path& dir)
{
    SceneCachePolicy policy;
    policy.dir = dir;
    policy.threads = 1;
    return policy;
}

TEST(SceneCacheAuto, BuiltOnceThenReusedUntouched)
{
    ScopedTempDir dir("cache-auto");
    PreparedScene first = prepareScene(parseSceneSpec("plant:20K"), policyIn(dir.path()));
    EXPECT_EQ(first.origin, SceneOrigin::CacheBuilt);
    EXPECT_TRUE(first.scene.view().hasLod()) << "the cache holds the preprocessed scene";
    ASSERT_EQ(first.cache, sceneCachePath(dir.path(), sceneInputHash(parseSceneSpec("plant:20K"))));
    auto written = std::filesystem::last_write_time(first.cache);
    struct stat before {};
    ASSERT_EQ(stat(first.cache.c_str(), &before), 0);

    PreparedScene second = prepareScene(parseSceneSpec("plant:20K"), policyIn(dir.path()));
    EXPECT_EQ(second.origin, SceneOrigin::CacheUsed);
    EXPECT_EQ(second.cache, first.cache);
    expectBitExact(first.scene, second.scene);
    EXPECT_EQ(std::filesystem::last_write_time(first.cache), written);
    struct stat after {};
    ASSERT_EQ(stat(first.cache.c_str(), &after), 0);
    EXPECT_EQ(after.st_ino, before.st_ino) << "a valid cache was rewritten";
}

TEST(SceneCacheAuto, DamagedTruncatedAndStaleCachesAreRebuilt)
{
    ScopedTempDir dir("cache-rebuild");
    PreparedScene fresh = prepareScene(parseSceneSpec("plant:20K"), policyIn(dir.path()));
    ASSERT_EQ(fresh.origin, SceneOrigin::CacheBuilt);
    const std::filesystem::path path = fresh.cache;
    const std::vector<std::byte> good = readBytes(path);

    SceneCacheSection vertices = CacheBytes{good}.section(SceneCacheSectionKind::Vertices);
    flipByte(path, vertices.offset + vertices.bytes - 3);
    PreparedScene damaged = prepareScene(parseSceneSpec("plant:20K"), policyIn(dir.path()));
    EXPECT_EQ(damaged.origin, SceneOrigin::CacheRebuilt);
    EXPECT_NE(damaged.note.find("checksum mismatch"), std::string::npos) << damaged.note;
    expectBitExact(fresh.scene, damaged.scene);
    EXPECT_EQ(readBytes(path), good);

    std::filesystem::resize_file(path, good.size() / 2);
    PreparedScene truncated = prepareScene(parseSceneSpec("plant:20K"), policyIn(dir.path()));
    EXPECT_EQ(truncated.origin, SceneOrigin::CacheRebuilt);
    EXPECT_NE(truncated.note.find("truncated"), std::string::npos) << truncated.note;
    EXPECT_EQ(readBytes(path), good);

    // A valid cache of another input under this input's name.
    writeSceneCache(path, tinyScene(false), "tiny", 77);
    PreparedScene stale = prepareScene(parseSceneSpec("plant:20K"), policyIn(dir.path()));
    EXPECT_EQ(stale.origin, SceneOrigin::CacheRebuilt);
    EXPECT_NE(stale.note.find("stale"), std::string::npos) << stale.note;
    expectBitExact(fresh.scene, stale.scene);
    EXPECT_EQ(readBytes(path), good);

    EXPECT_EQ(prepareScene(parseSceneSpec("plant:20K"), policyIn(dir.path())).origin, SceneOrigin::CacheUsed);
}

TEST(SceneCacheAuto, AnUnusableCacheDirectoryIsNotAnError)
{
    ScopedTempDir dir("cache-unusable");
    std::ofstream(dir / "file") << "x";
    PreparedScene prepared = prepareScene(parseSceneSpec("plant:20K"), policyIn(dir / "file" / "cache"));
    EXPECT_EQ(prepared.origin, SceneOrigin::Preprocessed);
    EXPECT_NE(prepared.note.find("cache directory"), std::string::npos) << prepared.note;
    EXPECT_FALSE(prepared.scene.objects.empty());
    EXPECT_TRUE(prepared.cache.empty());
}

TEST(SceneCacheAuto, NoCacheReadsAndWritesNothing)
{
    ScopedTempDir dir("cache-none");
    SceneCachePolicy policy = policyIn(dir.path());
    policy.enabled = false;
    PreparedScene prepared = prepareScene(parseSceneSpec("plant:20K"), policy);
    EXPECT_EQ(prepared.origin, SceneOrigin::Preprocessed);
    EXPECT_FALSE(prepared.scene.objects.empty());
    EXPECT_TRUE(std::filesystem::is_empty(dir.path()));
}

TEST(SceneCacheAuto, ACacheNamedAsTheSceneIsLoadedAsItIs)
{
    ScopedTempDir dir("cache-named");
    Scene scene = tinyScene(true);
    writeSceneCache(dir / "tiny.tcache", scene, "tiny", 3);
    PreparedScene prepared = prepareScene(parseSceneSpec((dir / "tiny.tcache").string()), policyIn(dir / "auto"));
    EXPECT_EQ(prepared.origin, SceneOrigin::CacheNamed);
    expectBitExact(scene, prepared.scene);
    EXPECT_FALSE(std::filesystem::exists(dir / "auto"));
    flipByte(dir / "tiny.tcache", 100);
    EXPECT_THROW(prepareScene(parseSceneSpec((dir / "tiny.tcache").string()), policyIn(dir / "auto")), InputError);
}

// ---- the executable --------------------------------------------------------------------------

TEST(SceneCacheCli, PrepWritesWhereInfoAndRenderLook)
{
    ScopedTempDir dir("cache-cli-prep");
    ProcessResult prep = runTessera({"--log-level", "off", "prep", "plant:20K", "--cache", dir.string()});
    ASSERT_EQ(prep.exit_code, 0) << prep.err;
    for (const char* field : {"wrote", "objects", "meshes", "triangles", "lod", "bytes", "seconds"})
        EXPECT_NE(prep.out.find(field), std::string::npos) << field << "\n" << prep.out;
    ProcessResult info = runTessera({"--log-level", "off", "info", "plant:20K", "--cache", dir.string()});
    ASSERT_EQ(info.exit_code, 0) << info.err;
    EXPECT_NE(info.out.find("(reused)"), std::string::npos) << info.out;
    EXPECT_NE(info.out.find("lod "), std::string::npos) << info.out;
}

TEST(SceneCacheCli, PrepWritesTheSameBytesWhateverTheThreads)
{
    ScopedTempDir dir("cache-cli-threads");
    ASSERT_EQ(runTessera({"--log-level", "off", "prep", "plant:20K", "--threads", "1", "-o", (dir / "1.tcache").string()}).exit_code, 0);
    ASSERT_EQ(runTessera({"--log-level", "off", "prep", "plant:20K", "--threads", "3", "-o", (dir / "3.tcache").string()}).exit_code, 0);
    EXPECT_EQ(readBytes(dir / "1.tcache"), readBytes(dir / "3.tcache"));
}

TEST(SceneCacheCli, PrepOfACacheChecksItAndPutsItWhereRenderLooks)
{
    ScopedTempDir dir("cache-cli-import");
    auto cache = dir / "p.tcache";
    ASSERT_EQ(runTessera({"--log-level", "off", "prep", "plant:20K", "-o", cache.string()}).exit_code, 0);
    ProcessResult copy = runTessera({"--log-level", "off", "prep", cache.string(), "--cache", (dir / "auto").string()});
    ASSERT_EQ(copy.exit_code, 0) << copy.err;
    EXPECT_EQ(readBytes(sceneCachePath(dir / "auto", sceneInputHash(parseSceneSpec("plant:20K")))), readBytes(cache));
    flipByte(cache, 4096 + 10);
    expectOneLineError(runTessera({"--log-level", "off", "prep", cache.string(), "--cache", (dir / "auto").string()}),
                       "(file damaged)");
}

TEST(SceneCacheCli, InfoReportsBuiltReusedRebuiltAndNone)
{
    ScopedTempDir dir("cache-cli-info");
    auto info = [&](std::vector<std::string> extra) {
        std::vector<std::string> args{"--log-level", "warn", "info", "plant:20K", "--cache", dir.string()};
        args.insert(args.end(), extra.begin(), extra.end());
        return runTessera(args);
    };
    ProcessResult built = info({});
    ASSERT_EQ(built.exit_code, 0) << built.err;
    EXPECT_NE(built.out.find("(built now)"), std::string::npos) << built.out;
    EXPECT_NE(info({}).out.find("(reused)"), std::string::npos);
    std::filesystem::path cache = sceneCachePath(dir.path(), sceneInputHash(parseSceneSpec("plant:20K")));
    flipByte(cache, 5000);
    ProcessResult rebuilt = info({});
    ASSERT_EQ(rebuilt.exit_code, 0) << rebuilt.err;
    EXPECT_NE(rebuilt.out.find("(rebuilt: "), std::string::npos) << rebuilt.out;
    // One warning line, naming the cache and the reason.
    EXPECT_EQ(std::count(rebuilt.err.begin(), rebuilt.err.end(), '\n'), 1) << rebuilt.err;
    EXPECT_NE(rebuilt.err.find(cache.string()), std::string::npos) << rebuilt.err;
    EXPECT_NE(rebuilt.err.find("rebuilding"), std::string::npos) << rebuilt.err;
    EXPECT_NE(info({"--no-cache"}).out.find("cache       none (--no-cache)"), std::string::npos);
}

// The number on info's "objects" line.
uint64_t objectsIn(const std::string& info)
{
    size_t at = info.find("objects ");
    return at == std::string::npos ? 0 : std::stoull(info.substr(info.find_first_not_of(' ', at + 8)));
}

TEST(SceneCacheCli, ReplicateAppliesAfterTheCache)
{
    ScopedTempDir dir("cache-cli-replicate");
    ASSERT_EQ(runTessera({"--log-level", "off", "prep", "plant:20K", "-o", (dir / "p.tcache").string()}).exit_code, 0);
    ProcessResult one = runTessera({"--log-level", "off", "info", (dir / "p.tcache").string()});
    ProcessResult six = runTessera({"--log-level", "off", "info", (dir / "p.tcache").string(), "--replicate", "2x3"});
    ASSERT_EQ(one.exit_code, 0) << one.err;
    ASSERT_EQ(six.exit_code, 0) << six.err;
    EXPECT_EQ(objectsIn(six.out), 6 * objectsIn(one.out));
    EXPECT_GT(objectsIn(one.out), 0u);
    EXPECT_NE(one.out.find("(named as the scene; built from plant:20K)"), std::string::npos) << one.out;
}

TEST(SceneCacheCli, ADamagedCacheNamedAsTheSceneExitsWith2AndOneLine)
{
    ScopedTempDir dir("cache-cli-damaged");
    auto good = dir / "good.tcache";
    ASSERT_EQ(runTessera({"--log-level", "off", "prep", "plant:20K", "-o", good.string()}).exit_code, 0);
    auto damaged = dir / "damaged.tcache";
    std::filesystem::copy_file(good, damaged);
    SceneCacheSection indices = CacheBytes{readBytes(damaged)}.section(SceneCacheSectionKind::Indices);
    flipByte(damaged, indices.offset + indices.bytes / 2);
    expectOneLineError(runTessera({"--log-level", "off", "info", damaged.string()}), "section 'indices' checksum mismatch");
    expectOneLineError(runTessera({"--log-level", "off", "render", "--scene", damaged.string(), "--tile", "64x48", "--out",
                                   (dir / "out").string()}),
                       damaged.string());
    auto truncated = dir / "truncated.bin";  // a cache by its magic, whatever its name
    std::filesystem::copy_file(good, truncated);
    std::filesystem::resize_file(truncated, 9000);
    expectOneLineError(runTessera({"--log-level", "off", "info", truncated.string()}), "truncated");
    expectOneLineError(runTessera({"--log-level", "off", "bench", "load", truncated.string()}), "truncated");
}

TEST(SceneCacheCli, RenderDrawsACacheNamedAsTheScene)
{
    ScopedTempDir dir("cache-cli-render");
    auto cache = dir / "p.tcache";
    ASSERT_EQ(runTessera({"--log-level", "off", "prep", "plant:20K", "-o", cache.string()}).exit_code, 0);
    ProcessResult run = runTessera({"--log-level", "warn", "render", "--scene", cache.string(), "--tile", "64x48", "--frames", "1",
                                    "--out", (dir / "out").string()});
    ASSERT_EQ(run.exit_code, 0) << run.err;
    EXPECT_NE(run.out.find("wrote 1 wall image"), std::string::npos) << run.out;
}

TEST(SceneCacheCli, ACacheRenderedFromItsMappingDrawsWhatTheSceneInMemoryDraws)
{
    // render maps a cache's geometry (mapSceneCache); --no-cache prepares the same scene in
    // memory. Alone and replicated, on a wall of two workers, the pictures are the same bytes.
    ScopedTempDir dir("cache-cli-mapped");
    auto cache = dir / "p.tcache";
    ASSERT_EQ(runTessera({"--log-level", "off", "prep", "plant:20K", "-o", cache.string()}).exit_code, 0);
    for (const char* replicate : {"1x1", "2x1"}) {
        SCOPED_TRACE(replicate);
        auto render = [&](const std::string& scene, const std::string& out, bool no_cache) {
            std::vector<std::string> args{"--log-level", "warn", "render", "--scene", scene,     "--replicate", replicate,
                                          "--wall",      "1x2",  "--tile", "64x48",  "--frames", "3",
                                          "--out",       (dir / out).string()};
            if (no_cache) args.push_back("--no-cache");
            ProcessResult run = runTessera(args);
            EXPECT_EQ(run.exit_code, 0) << run.err;
            return readBytes(dir / out / "wall-0002.png");
        };
        std::vector<std::byte> mapped = render(cache.string(), std::string("mapped-") + replicate, false);
        std::vector<std::byte> in_memory = render("plant:20K", std::string("memory-") + replicate, true);
        ASSERT_FALSE(mapped.empty());
        EXPECT_EQ(mapped, in_memory);
    }
}

}  // namespace
}  // namespace tessera
