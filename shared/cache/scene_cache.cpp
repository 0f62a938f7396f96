#include "cache/scene_cache.h"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <bit>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <exception>
#include <memory>
#include <system_error>
#include <thread>
#include <type_traits>
#include <vector>

#include <fmt/format.h>
#include <xxhash.h>

#include "lod/prepare_lod.h"
#include "util/align.h"
#include "util/error.h"
#include "util/huge_pages.h"

namespace tessera {

static_assert(std::endian::native == std::endian::little, "the cache format is little-endian");
static_assert(std::is_trivially_copyable_v<Vertex> && std::is_trivially_copyable_v<Mesh> &&
              std::is_trivially_copyable_v<Object> && std::is_trivially_copyable_v<LodStep>);

namespace {

// Reads and hashes go in pieces small enough to be hashed while still in the cache.
constexpr size_t kPiece = size_t{1} << 20;
constexpr uint64_t kMaxNameBytes = uint64_t{1} << 16;
// Below this a second thread costs more than it saves.
constexpr uint64_t kParallelBytes = uint64_t{32} << 20;

struct SectionType {
    SceneCacheSectionKind kind;
    const char* name;
    uint32_t element_bytes;
};

// The order in which writeSceneCache lays the sections out; the index is a section's slot.
constexpr std::array<SectionType, kSceneCacheSectionCount> kSectionTypes{{
    {SceneCacheSectionKind::Name, "name", 1},
    {SceneCacheSectionKind::Meshes, "meshes", sizeof(Mesh)},
    {SceneCacheSectionKind::Objects, "objects", sizeof(Object)},
    {SceneCacheSectionKind::Vertices, "vertices", sizeof(Vertex)},
    {SceneCacheSectionKind::Indices, "indices", sizeof(uint32_t)},
    {SceneCacheSectionKind::CollapseTo, "collapse_to", sizeof(uint32_t)},
    {SceneCacheSectionKind::LodSteps, "lod_steps", sizeof(LodStep)},
    {SceneCacheSectionKind::HierarchyNodes, "hierarchy_nodes", sizeof(HierarchyNode)},
    {SceneCacheSectionKind::HierarchySlots, "hierarchy_slots", sizeof(uint32_t)},
}};
enum Slot : size_t { kName, kMeshes, kObjects, kVertices, kIndices, kCollapseTo, kLodSteps, kHierarchyNodes, kHierarchySlots };

int slotOf(uint32_t kind)
{
    for (size_t i = 0; i < kSectionTypes.size(); ++i)
        if (uint32_t(kSectionTypes[i].kind) == kind) return int(i);
    return -1;
}


constexpr uint64_t kTableBytes = uint64_t{kSceneCacheSectionCount} * sizeof(SceneCacheSection);

uint64_t checksumOf(const void* data, size_t bytes) { return XXH3_64bits(data, bytes); }

uint64_t headerChecksum(const SceneCacheHeader& h) { return checksumOf(&h, offsetof(SceneCacheHeader, header_checksum)); }

// ---- writing ---------------------------------------------------------------------------------

struct Encoded {
    SceneCacheHeader header{};
    std::vector<std::byte> metadata;  // header, table, source spec and zeros up to the first section
    std::array<std::span<const std::byte>, kSceneCacheSectionCount> data;
    std::array<SceneCacheSection, kSceneCacheSectionCount> table{};
};

template <typename T>
std::span<const std::byte> bytesOf(const std::vector<T>& v)
{
    return std::as_bytes(std::span<const T>(v));
}

Encoded encode(const Scene& scene, const std::string& source_spec, uint64_t input_hash)
{
    Encoded e;
    std::string source = source_spec.substr(0, kSceneCacheMaxSourceBytes);
    e.data[kName] = std::as_bytes(std::span<const char>(scene.name.data(), std::min<size_t>(scene.name.size(), kMaxNameBytes)));
    e.data[kMeshes] = bytesOf(scene.meshes);
    e.data[kObjects] = bytesOf(scene.objects);
    e.data[kVertices] = bytesOf(scene.vertices);
    e.data[kIndices] = bytesOf(scene.indices);
    e.data[kCollapseTo] = bytesOf(scene.collapse_to);
    e.data[kLodSteps] = bytesOf(scene.lod_steps);
    // A replicated scene's hierarchy holds copies the file cannot: it is rebuilt on loading.
    if (scene.hierarchy.copy_offsets.size() == 1 && scene.hierarchy.view().covers(scene.objects.size())) {
        e.data[kHierarchyNodes] = bytesOf(scene.hierarchy.nodes);
        e.data[kHierarchySlots] = bytesOf(scene.hierarchy.slots);
    }
    uint64_t metadata_end = sizeof(SceneCacheHeader) + kTableBytes + source.size();
    uint64_t at = alignUp(metadata_end, kSceneCacheAlign);
    for (size_t i = 0; i < kSectionTypes.size(); ++i) {
        SceneCacheSection& s = e.table[i];
        s.kind = uint32_t(kSectionTypes[i].kind);
        s.element_bytes = kSectionTypes[i].element_bytes;
        s.offset = at;
        s.bytes = e.data[i].size();
        s.count = s.bytes / s.element_bytes;
        s.checksum = checksumOf(e.data[i].data(), e.data[i].size());
        at = alignUp(at + s.bytes, kSceneCacheAlign);
    }
    uint64_t total = e.table.back().offset + e.table.back().bytes;

    SceneCacheHeader& h = e.header;
    std::memcpy(h.magic, kSceneCacheMagic, sizeof h.magic);
    h.version = kSceneCacheVersion;
    h.header_bytes = sizeof(SceneCacheHeader);
    h.total_bytes = total;
    h.input_hash = input_hash;
    h.lod_version = kLodPreprocessVersion;
    h.flags = scene.collapse_to.empty() ? 0 : kSceneCacheHasLod;
    h.table_offset = sizeof(SceneCacheHeader);
    h.section_count = kSceneCacheSectionCount;
    h.section_entry_bytes = sizeof(SceneCacheSection);
    h.source_bytes = uint32_t(source.size());

    e.metadata.assign(size_t(e.table.front().offset), std::byte{0});
    std::byte* table = e.metadata.data() + sizeof(SceneCacheHeader);
    std::memcpy(table, e.table.data(), kTableBytes);
    std::memcpy(table + kTableBytes, source.data(), source.size());
    h.table_checksum = checksumOf(table, kTableBytes + source.size());
    h.header_checksum = headerChecksum(h);
    std::memcpy(e.metadata.data(), &h, sizeof h);
    return e;
}

// Calls write(bytes) for the whole file in order, zero padding included.
template <typename Write>
void emit(const Encoded& e, Write&& write)
{
    static const std::array<std::byte, kSceneCacheAlign> zeros{};
    write(std::span<const std::byte>(e.metadata));
    uint64_t at = e.metadata.size();
    for (size_t i = 0; i < e.table.size(); ++i) {
        const SceneCacheSection& s = e.table[i];
        while (at < s.offset) {
            size_t n = size_t(std::min<uint64_t>(s.offset - at, zeros.size()));
            write(std::span<const std::byte>(zeros.data(), n));
            at += n;
        }
        for (size_t done = 0; done < e.data[i].size(); done += kPiece * 64)
            write(e.data[i].subspan(done, std::min(kPiece * 64, e.data[i].size() - done)));
        at += s.bytes;
    }
}

std::string errnoText() { return std::strerror(errno); }


// ---- reading ---------------------------------------------------------------------------------

// Where a cache's bytes come from: memory or a file descriptor.
class ByteSource {
public:
    virtual ~ByteSource() = default;
    virtual uint64_t size() const = 0;
    // Exactly `bytes` bytes at `offset`, which the caller has checked lie inside size().
    virtual bool read(uint64_t offset, void* out, size_t bytes) = 0;
};

class MemorySource final : public ByteSource {
public:
    explicit MemorySource(std::span<const std::byte> bytes) : bytes_(bytes) {}
    uint64_t size() const override { return bytes_.size(); }
    bool read(uint64_t offset, void* out, size_t bytes) override
    {
        if (offset > bytes_.size() || bytes > bytes_.size() - offset) return false;
        if (bytes) std::memcpy(out, bytes_.data() + offset, bytes);
        return true;
    }

private:
    std::span<const std::byte> bytes_;
};

class FileSource final : public ByteSource {
public:
    FileSource(int fd, uint64_t size) : fd_(fd), size_(size) {}
    ~FileSource() override { ::close(fd_); }
    FileSource(const FileSource&) = delete;
    FileSource& operator=(const FileSource&) = delete;
    uint64_t size() const override { return size_; }
    bool read(uint64_t offset, void* out, size_t bytes) override
    {
        auto* p = static_cast<char*>(out);
        while (bytes > 0) {
            ssize_t n = ::pread(fd_, p, bytes, off_t(offset));
            if (n < 0 && errno == EINTR) continue;
            if (n <= 0) return false;  // an error, or the file shrank under us
            p += n;
            offset += uint64_t(n);
            bytes -= size_t(n);
        }
        return true;
    }

private:
    int fd_;
    uint64_t size_;
};

// Opens a regular file for reading without blocking on a FIFO; -1 with `error` otherwise.
int openRegular(const std::filesystem::path& path, uint64_t& size, std::string& error, bool& missing)
{
    missing = false;
    int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK);
    if (fd < 0) {
        missing = errno == ENOENT || errno == ENOTDIR;
        error = errnoText();
        return -1;
    }
    struct stat st {};
    if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
        error = S_ISDIR(st.st_mode) ? "is a directory" : "is not a regular file";
        ::close(fd);
        return -1;
    }
    size = uint64_t(st.st_size);
    return fd;
}

class Reader {
public:
    // With `mapping` (whose bytes `source` reads), the geometry and LOD arrays are checked
    // where they lie in it instead of being read (mapSceneCache).
    Reader(ByteSource& source, const std::string& label, std::optional<uint64_t> expected, const MappedFile* mapping = nullptr)
        : source_(source), label_(label), expected_(expected), mapping_(mapping)
    {
    }

    SceneCacheRead run()
    {
        try {
            readAll();
            result_.status = SceneCacheStatus::Ok;
        } catch (const Problem&) {
            result_.scene = Scene();
            result_.mapped.reset();
        }
        // What the checks read (checkScene reads every page again, so letting sections go one
        // by one would only read them twice); the caller reads again what it needs.
        if (mapping_) mapping_->release();
        return std::move(result_);
    }

private:
    struct Problem {};

    template <typename... Args>
    [[noreturn]] void fail(SceneCacheStatus status, fmt::format_string<Args...> format, Args&&... args)
    {
        result_.status = status;
        result_.error = fmt::format("tessera-cache {}: {}", label_, fmt::format(format, std::forward<Args>(args)...));
        throw Problem{};
    }

    void readExactly(uint64_t offset, void* out, size_t bytes, const char* what)
    {
        if (!source_.read(offset, out, bytes)) fail(SceneCacheStatus::Unreadable, "cannot read the {} (read error)", what);
    }

    void readAll()
    {
        const uint64_t size = source_.size();
        readHeader(size);
        if (expected_ && header_.input_hash != *expected_)
            fail(SceneCacheStatus::Stale, "stale: built from {} with input hash {:016x}, not from this input ({:016x})",
                 result_.info.source.empty() ? "another input" : result_.info.source, header_.input_hash, *expected_);
        checkSections(size);
        checkPadding(size);
        readSections();
        checkScene();
    }

    void readHeader(uint64_t size)
    {
        char magic[sizeof kSceneCacheMagic] = {};
        size_t head = size_t(std::min<uint64_t>(size, sizeof magic));
        readExactly(0, magic, head, "header");
        if (std::memcmp(magic, kSceneCacheMagic, head) != 0 || size == 0)
            fail(SceneCacheStatus::NotACache, "not a Tessera scene cache (wrong magic)");
        if (size < sizeof(SceneCacheHeader))
            fail(SceneCacheStatus::Damaged, "truncated: {} bytes, less than the {}-byte header (file damaged)", size,
                 sizeof(SceneCacheHeader));
        readExactly(0, &header_, sizeof header_, "header");
        const SceneCacheHeader& h = header_;
        if (h.version != kSceneCacheVersion)
            fail(SceneCacheStatus::Version, "cache format version {}, but this build reads version {} (rebuild it with tessera prep)",
                 h.version, kSceneCacheVersion);
        if (h.header_bytes != sizeof(SceneCacheHeader))
            fail(SceneCacheStatus::Damaged, "header size {} is not {} (file damaged)", h.header_bytes, sizeof(SceneCacheHeader));
        if (headerChecksum(h) != h.header_checksum) fail(SceneCacheStatus::Damaged, "header checksum mismatch (file damaged)");
        if (h.total_bytes > size)
            fail(SceneCacheStatus::Damaged, "truncated: the header says {} bytes, the file has {} (file damaged)", h.total_bytes, size);
        if (h.total_bytes < size)
            fail(SceneCacheStatus::Damaged, "{} bytes, but the header says {} (trailing data)", size, h.total_bytes);
        if (h.table_offset != sizeof(SceneCacheHeader) || h.section_count != kSceneCacheSectionCount ||
            h.section_entry_bytes != sizeof(SceneCacheSection))
            fail(SceneCacheStatus::Damaged, "section table of {} entries of {} bytes at {} is not this version's", h.section_count,
                 h.section_entry_bytes, h.table_offset);
        if (h.source_bytes > kSceneCacheMaxSourceBytes)
            fail(SceneCacheStatus::Damaged, "source spec of {} bytes is longer than {}", h.source_bytes, kSceneCacheMaxSourceBytes);
        if ((h.flags & ~kSceneCacheHasLod) != 0) fail(SceneCacheStatus::Damaged, "unknown flags {:#x}", h.flags);
        if (h.reserved0 != 0 || std::any_of(std::begin(h.reserved), std::end(h.reserved), [](uint64_t r) { return r != 0; }))
            fail(SceneCacheStatus::Damaged, "reserved header fields are not zero");
        metadata_end_ = h.table_offset + kTableBytes + h.source_bytes;
        if (metadata_end_ > size) fail(SceneCacheStatus::Damaged, "truncated inside the section table (file damaged)");
        std::vector<std::byte> table(size_t(kTableBytes + h.source_bytes));
        readExactly(h.table_offset, table.data(), table.size(), "section table");
        if (checksumOf(table.data(), table.size()) != h.table_checksum)
            fail(SceneCacheStatus::Damaged, "section table checksum mismatch (file damaged)");
        std::memcpy(entries_.data(), table.data(), size_t(kTableBytes));
        result_.info.source.assign(reinterpret_cast<const char*>(table.data() + kTableBytes), h.source_bytes);
        result_.info.input_hash = h.input_hash;
        result_.info.lod_version = h.lod_version;
        result_.info.has_lod = (h.flags & kSceneCacheHasLod) != 0;
        result_.info.bytes = h.total_bytes;
    }

    void checkSections(uint64_t size)
    {
        std::array<bool, kSceneCacheSectionCount> seen{};
        for (const SceneCacheSection& s : entries_) {
            int slot = slotOf(s.kind);
            if (slot < 0) fail(SceneCacheStatus::Damaged, "unknown section kind {}", s.kind);
            const SectionType& type = kSectionTypes[size_t(slot)];
            if (seen[size_t(slot)]) fail(SceneCacheStatus::Damaged, "section '{}' appears twice", type.name);
            seen[size_t(slot)] = true;
            if (s.element_bytes != type.element_bytes)
                fail(SceneCacheStatus::Damaged, "section '{}' has {}-byte elements, expected {}", type.name, s.element_bytes,
                     type.element_bytes);
            if (s.bytes % s.element_bytes != 0 || s.count != s.bytes / s.element_bytes)
                fail(SceneCacheStatus::Damaged, "section '{}' holds {} bytes, not {} elements of {} bytes", type.name, s.bytes, s.count,
                     s.element_bytes);
            if (s.offset % kSceneCacheAlign != 0)
                fail(SceneCacheStatus::Damaged, "section '{}' at offset {} is not {}-byte aligned", type.name, s.offset, kSceneCacheAlign);
            if (s.offset < metadata_end_)
                fail(SceneCacheStatus::Damaged, "section '{}' at offset {} overlaps the header", type.name, s.offset);
            if (s.offset > size || s.bytes > size - s.offset)
                fail(SceneCacheStatus::Damaged, "section '{}' ({} bytes at {}) runs past the end of the {}-byte file", type.name, s.bytes,
                     s.offset, size);
            if (s.reserved != 0) fail(SceneCacheStatus::Damaged, "section '{}': reserved field is not zero", type.name);
            sections_[size_t(slot)] = s;
        }
        std::array<size_t, kSceneCacheSectionCount> order{};
        for (size_t i = 0; i < order.size(); ++i) order[i] = i;
        std::sort(order.begin(), order.end(), [&](size_t a, size_t b) { return sections_[a].offset < sections_[b].offset; });
        for (size_t i = 1; i < order.size(); ++i) {
            const SceneCacheSection& a = sections_[order[i - 1]];
            const SceneCacheSection& b = sections_[order[i]];
            if (a.bytes > 0 && b.bytes > 0 && a.offset + a.bytes > b.offset)
                fail(SceneCacheStatus::Damaged, "sections '{}' and '{}' overlap", kSectionTypes[order[i - 1]].name,
                     kSectionTypes[order[i]].name);
        }
        if (sections_[kName].bytes > kMaxNameBytes)
            fail(SceneCacheStatus::Damaged, "scene name of {} bytes is longer than {}", sections_[kName].bytes, kMaxNameBytes);
        if (sections_[kMeshes].count > UINT32_MAX) fail(SceneCacheStatus::Damaged, "{} meshes, more than objects can address", sections_[kMeshes].count);
        uint64_t vertices = sections_[kVertices].count;
        uint64_t collapse = sections_[kCollapseTo].count, steps = sections_[kLodSteps].count;
        if (result_.info.has_lod ? (collapse != vertices || steps != vertices) : (collapse != 0 || steps != 0))
            fail(SceneCacheStatus::Damaged, "LOD arrays of {} and {} entries do not match {} vertices{}", collapse, steps, vertices,
                 result_.info.has_lod ? "" : " without LOD");
        if (result_.info.has_lod && vertices == 0) fail(SceneCacheStatus::Damaged, "LOD flag set without vertices");
        if ((sections_[kHierarchyNodes].count == 0) != (sections_[kHierarchySlots].count == 0))
            fail(SceneCacheStatus::Damaged, "a hierarchy of {} nodes over {} slots", sections_[kHierarchyNodes].count,
                 sections_[kHierarchySlots].count);
    }

    // Every byte outside the header, table and sections is zero, so that no bit of the file
    // goes unchecked.
    void checkPadding(uint64_t size)
    {
        std::array<size_t, kSceneCacheSectionCount> order{};
        for (size_t i = 0; i < order.size(); ++i) order[i] = i;
        std::sort(order.begin(), order.end(), [&](size_t a, size_t b) { return sections_[a].offset < sections_[b].offset; });
        std::vector<std::byte> buffer;
        auto checkZero = [&](uint64_t from, uint64_t to) {
            while (from < to) {
                size_t n = size_t(std::min<uint64_t>(to - from, kPiece));
                buffer.resize(n);
                readExactly(from, buffer.data(), n, "padding");
                auto nonzero = std::find_if(buffer.begin(), buffer.end(), [](std::byte b) { return b != std::byte{0}; });
                if (nonzero != buffer.end())
                    fail(SceneCacheStatus::Damaged, "non-zero byte in the padding at offset {} (file damaged)",
                         from + uint64_t(nonzero - buffer.begin()));
                from += n;
            }
        };
        uint64_t at = metadata_end_;
        for (size_t i : order) {
            const SceneCacheSection& s = sections_[i];
            if (s.offset > at) checkZero(at, s.offset);
            at = std::max(at, s.offset + s.bytes);
        }
        checkZero(at, size);
    }

    enum class SectionProblem { None, ReadError, Checksum };

    // Reads a section into `out` (exactly its bytes long), hashing each piece as it arrives.
    // Touches nothing but `out`: sections are read on two threads.
    SectionProblem loadSection(size_t slot, void* out) const
    {
        const SceneCacheSection& s = sections_[slot];
        std::unique_ptr<XXH3_state_t, decltype(&XXH3_freeState)> state(XXH3_createState(), &XXH3_freeState);
        if (!state) throw std::bad_alloc();
        XXH3_64bits_reset(state.get());
        auto* p = static_cast<std::byte*>(out);
        for (uint64_t done = 0; done < s.bytes; done += kPiece) {
            size_t n = size_t(std::min<uint64_t>(s.bytes - done, kPiece));
            if (!source_.read(s.offset + done, p + done, n)) return SectionProblem::ReadError;
            XXH3_64bits_update(state.get(), p + done, n);
        }
        return XXH3_64bits_digest(state.get()) == s.checksum ? SectionProblem::None : SectionProblem::Checksum;
    }

    // Large arrays go on transparent huge pages before they are first touched: faulting in
    // 4 KiB pages one by one costs more than reading the file (as gltf_loader.cpp does).
    template <typename T>
    SectionProblem loadArray(size_t slot, std::vector<T>& out) const
    {
        size_t count = size_t(sections_[slot].count);
        out.clear();
        out.reserve(count);
        adviseHugePages(out.data(), count * sizeof(T));
        out.resize(count);
        return loadSection(slot, out.data());
    }

    // A section checked where it lies in the mapping.
    template <typename T>
    SectionProblem viewArray(size_t slot, std::span<const T>& out) const
    {
        const SceneCacheSection& s = sections_[slot];
        const auto* at = reinterpret_cast<const std::byte*>(mapping_->bytes().data()) + s.offset;  // inside: checkSections
        out = std::span<const T>(reinterpret_cast<const T*>(at), size_t(s.count));  // 4096-aligned in a page-aligned mapping
        return checksumOf(at, size_t(s.bytes)) == s.checksum ? SectionProblem::None : SectionProblem::Checksum;
    }

    void check(size_t slot, SectionProblem problem)
    {
        if (problem == SectionProblem::ReadError)
            fail(SceneCacheStatus::Unreadable, "cannot read section '{}' (read error)", kSectionTypes[slot].name);
        if (problem == SectionProblem::Checksum)
            fail(SceneCacheStatus::Damaged, "section '{}' checksum mismatch (file damaged)", kSectionTypes[slot].name);
    }

    void readSections()
    {
        Scene& scene = result_.scene;
        if (mapping_) {
            MappedGeometry& g = result_.mapped.emplace();
            check(kVertices, viewArray(kVertices, g.vertices));
            check(kIndices, viewArray(kIndices, g.indices));
            check(kCollapseTo, viewArray(kCollapseTo, g.collapse_to));
            check(kLodSteps, viewArray(kLodSteps, g.lod_steps));
        }
        // The vertices, usually the largest section, are read on a second thread beside the
        // rest: most of a large load is the kernel clearing fresh pages, which then runs on
        // two cores.
        SectionProblem vertex_problem = SectionProblem::None;
        std::exception_ptr vertex_error;
        std::thread helper;
        if (!mapping_ && sections_[kVertices].bytes >= kParallelBytes) {
            try {
                helper = std::thread([&] {
                    try {
                        vertex_problem = loadArray(kVertices, scene.vertices);
                    } catch (...) {
                        vertex_error = std::current_exception();
                    }
                });
            } catch (const std::system_error&) {
            }
        }
        struct Join {
            std::thread& t;
            ~Join()
            {
                if (t.joinable()) t.join();
            }
        } join{helper};
        const bool vertices_apart = helper.joinable();

        scene.name.resize(size_t(sections_[kName].bytes));
        check(kName, loadSection(kName, scene.name.data()));
        check(kMeshes, loadArray(kMeshes, scene.meshes));
        check(kObjects, loadArray(kObjects, scene.objects));
        if (!mapping_) {
            if (!vertices_apart) check(kVertices, loadArray(kVertices, scene.vertices));
            check(kIndices, loadArray(kIndices, scene.indices));
            check(kCollapseTo, loadArray(kCollapseTo, scene.collapse_to));
            check(kLodSteps, loadArray(kLodSteps, scene.lod_steps));
        }
        check(kHierarchyNodes, loadArray(kHierarchyNodes, scene.hierarchy.nodes));
        check(kHierarchySlots, loadArray(kHierarchySlots, scene.hierarchy.slots));
        // The proxies are the objects after the block, one per node that names one.
        scene.hierarchy.copy_offsets.assign(1, glm::vec3(0.0f));
        scene.hierarchy.block_proxies = uint32_t(std::count_if(scene.hierarchy.nodes.begin(), scene.hierarchy.nodes.end(),
                                                               [](const HierarchyNode& n) { return n.proxy != 0; }));
        scene.hierarchy.block_objects =
            uint32_t(std::min<size_t>(scene.objects.size() - std::min<size_t>(scene.objects.size(), scene.hierarchy.block_proxies), UINT32_MAX));
        if (vertices_apart) {
            helper.join();
            if (vertex_error) std::rethrow_exception(vertex_error);
            check(kVertices, vertex_problem);
        }
    }

    static bool finite(const Aabb& b)
    {
        for (int i = 0; i < 3; ++i)
            if (!std::isfinite(b.min[i]) || !std::isfinite(b.max[i])) return false;
        return true;
    }

    // What a well-formed file may still get wrong: ranges that overflow or leave the arrays
    // (before validateScene and validateLod, which add first + count), bounds that are not
    // numbers; then the scene's and the LOD's own invariants (LOD chains that would not end).
    void checkScene()
    {
        const SceneView scene = result_.view();
        for (size_t m = 0; m < scene.meshes.size(); ++m) {
            const Mesh& mesh = scene.meshes[m];
            if (mesh.first_vertex > scene.vertices.size() || mesh.vertex_count > scene.vertices.size() - mesh.first_vertex ||
                mesh.first_index > scene.indices.size() || mesh.index_count > scene.indices.size() - mesh.first_index)
                fail(SceneCacheStatus::Damaged, "mesh {} lies outside the geometry arrays", m);
            if (mesh.first_index % 3 != 0 || mesh.index_count % 3 != 0)
                fail(SceneCacheStatus::Damaged, "mesh {} does not start and end on a whole triangle", m);
            if (!mesh.bounds.empty() && !finite(mesh.bounds)) fail(SceneCacheStatus::Damaged, "mesh {} has non-finite bounds", m);
        }
        for (size_t o = 0; o < scene.objects.size(); ++o) {
            const Object& object = scene.objects[o];
            if (!object.world_bounds.empty() && !finite(object.world_bounds))
                fail(SceneCacheStatus::Damaged, "object {} has non-finite bounds", o);
        }
        // Both report "SOURCE: problem"; with an empty source the problem is what is left.
        try {
            validateScene(scene, "");
            validateLod(scene, "");
            validateHierarchy(scene.hierarchy, scene.objects, "");
        } catch (const InputError& e) {
            std::string what = e.what();
            if (what.starts_with(": ")) what.erase(0, 2);
            fail(SceneCacheStatus::Damaged, "{}", what);
        }
    }

    ByteSource& source_;
    const std::string& label_;
    std::optional<uint64_t> expected_;
    const MappedFile* mapping_;
    SceneCacheRead result_;
    SceneCacheHeader header_{};
    uint64_t metadata_end_ = 0;
    std::array<SceneCacheSection, kSceneCacheSectionCount> entries_{};   // as the table lists them
    std::array<SceneCacheSection, kSceneCacheSectionCount> sections_{};  // by slot
};

}  // namespace

uint64_t sceneCacheChecksum(const void* data, size_t bytes) { return checksumOf(data, bytes); }

bool isSceneCacheFile(const std::filesystem::path& path)
{
    uint64_t size = 0;
    std::string error;
    bool missing = false;
    int fd = openRegular(path, size, error, missing);
    if (fd < 0) return false;
    FileSource file(fd, size);
    char magic[sizeof kSceneCacheMagic];
    return size >= sizeof magic && file.read(0, magic, sizeof magic) && std::memcmp(magic, kSceneCacheMagic, sizeof magic) == 0;
}

std::vector<std::byte> encodeSceneCache(const Scene& scene, const std::string& source, uint64_t input_hash)
{
    Encoded e = encode(scene, source, input_hash);
    std::vector<std::byte> out;
    out.reserve(size_t(e.header.total_bytes));
    emit(e, [&](std::span<const std::byte> bytes) { out.insert(out.end(), bytes.begin(), bytes.end()); });
    return out;
}

uint64_t writeSceneCache(const std::filesystem::path& path, const Scene& scene, const std::string& source, uint64_t input_hash)
{
    auto failWrite = [&](const std::string& why) { failInput("tessera-cache {}: cannot write: {}", path.string(), why); };
    Encoded e = encode(scene, source, input_hash);
    std::filesystem::path dir = path.parent_path().empty() ? std::filesystem::path(".") : path.parent_path();

    // A name of our own beside the target: the rename below is atomic only within a file system.
    static std::atomic<uint32_t> counter{0};
    std::filesystem::path temp;
    int fd = -1;
    for (int attempt = 0; fd < 0; ++attempt) {
        temp = dir / fmt::format(".{}.tmp-{}-{}", path.filename().string(), ::getpid(), counter++);
        fd = ::open(temp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
        if (fd < 0 && (errno != EEXIST || attempt > 100)) failWrite(errnoText());
    }
    bool ok = true;
    std::string why;
    emit(e, [&](std::span<const std::byte> bytes) {
        const auto* p = reinterpret_cast<const char*>(bytes.data());
        size_t left = bytes.size();
        while (ok && left > 0) {
            ssize_t n = ::write(fd, p, left);
            if (n < 0 && errno == EINTR) continue;
            if (n <= 0) {
                ok = false;
                why = n < 0 ? errnoText() : "short write";
                break;
            }
            p += n;
            left -= size_t(n);
        }
    });
    auto check = [&](bool success) {
        if (ok && !success) {
            ok = false;
            why = errnoText();
        }
    };
    if (ok) check(::fsync(fd) == 0);
    check(::close(fd) == 0);
    if (ok) check(::rename(temp.c_str(), path.c_str()) == 0);
    if (!ok) {
        ::unlink(temp.c_str());
        failWrite(why);
    }
    // The rename itself lasts once the directory is on disk.
    if (int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC); dfd >= 0) {
        ::fsync(dfd);
        ::close(dfd);
    }
    return e.header.total_bytes;
}

SceneView MappedGeometry::view(const Scene& scene) const
{
    SceneView v = scene.view();
    v.vertices = vertices;
    v.indices = indices;
    v.collapse_to = collapse_to;
    v.lod_steps = lod_steps;
    return v;
}

namespace {

SceneCacheRead cannotRead(const std::string& label, const std::string& error, bool missing)
{
    SceneCacheRead out;
    out.status = missing ? SceneCacheStatus::Missing : SceneCacheStatus::Unreadable;
    out.error = fmt::format("tessera-cache {}: cannot read: {}", label, error);
    return out;
}

// Opens the cache at `path` as a regular file and hands `read` its descriptor, size and label.
template <typename Read>
SceneCacheRead readOpened(const std::filesystem::path& path, Read&& read)
{
    std::string label = path.string();
    uint64_t size = 0;
    std::string error;
    bool missing = false;
    int fd = openRegular(path, size, error, missing);
    if (fd < 0) return cannotRead(label, error, missing);
    return read(fd, size, label);
}

}  // namespace

SceneCacheRead readSceneCache(const std::filesystem::path& path, std::optional<uint64_t> expected_input_hash)
{
    return readOpened(path, [&](int fd, uint64_t size, const std::string& label) {
        ::posix_fadvise(fd, 0, 0, POSIX_FADV_SEQUENTIAL);
        FileSource file(fd, size);  // closes fd
        return Reader(file, label, expected_input_hash).run();
    });
}

SceneCacheRead mapSceneCache(const std::filesystem::path& path, std::optional<uint64_t> expected_input_hash)
{
    return readOpened(path, [&](int fd, uint64_t size, const std::string& label) {
        std::string error;
        std::optional<MappedFile> mapping = MappedFile::map(fd, size, error);
        ::close(fd);  // the mapping keeps the file
        if (!mapping) return cannotRead(label, error, false);
        MemorySource bytes(std::as_bytes(mapping->bytes()));
        SceneCacheRead out = Reader(bytes, label, expected_input_hash, &*mapping).run();
        if (out.ok()) out.mapped->file = std::move(*mapping);  // the views stay: the mapping does not move
        return out;
    });
}

SceneCacheRead decodeSceneCache(std::span<const std::byte> bytes, const std::string& label, std::optional<uint64_t> expected_input_hash)
{
    MemorySource memory(bytes);
    return Reader(memory, label, expected_input_hash).run();
}

Scene loadSceneCache(const std::filesystem::path& path, SceneCacheInfo* info)
{
    SceneCacheRead read = readSceneCache(path);
    if (!read.ok()) throw InputError(read.error);
    if (info) *info = read.info;
    return std::move(read.scene);
}

}  // namespace tessera
