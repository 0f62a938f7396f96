#include "cache/crowd_cache.h"

#include <cstring>
#include <fstream>
#include <stdexcept>
#include <type_traits>
#include <vector>

#include <fmt/format.h>
#include <xxhash.h>

#include "cache/scene_cache.h"
#include "lod/prepare_lod.h"
#include "util/error.h"

namespace tessera {
namespace {

constexpr uint64_t kMagic = 0x31445743'43534554ull;  // "TESCCWD1"
constexpr uint64_t kMaxPayload = 1ull << 32;

struct CrowdCacheHeader {
    uint64_t magic;
    uint32_t version;
    uint32_t header_bytes;
    uint64_t input_hash;
    uint64_t payload_bytes;
    uint64_t payload_checksum;
};

// Appends plain arrays, each as its count then its bytes.
struct Writer {
    std::vector<std::byte> bytes;
    template <typename T>
    void array(std::span<const T> values)
    {
        static_assert(std::is_trivially_copyable_v<T>);
        uint64_t count = values.size();
        append(&count, sizeof count);
        append(values.data(), values.size_bytes());
    }
    void append(const void* data, size_t size)
    {
        if (size == 0) return;
        const auto* p = static_cast<const std::byte*>(data);
        bytes.insert(bytes.end(), p, p + size);
    }
};

// Reads them back, every count checked against what is left.
struct Reader {
    std::span<const std::byte> bytes;
    size_t at = 0;
    template <typename T>
    std::vector<T> array(const char* what)
    {
        uint64_t count = 0;
        take(&count, sizeof count, what);
        if (count > (bytes.size() - at) / std::max<size_t>(1, sizeof(T)))
            throw std::runtime_error(fmt::format("its {} array runs past the file's end", what));
        std::vector<T> out(count);
        take(out.data(), count * sizeof(T), what);
        return out;
    }
    void take(void* data, size_t size, const char* what)
    {
        if (size > bytes.size() - at) throw std::runtime_error(fmt::format("its {} runs past the file's end", what));
        if (size) std::memcpy(data, bytes.data() + at, size);
        at += size;
    }
};

struct Hash {
    XXH3_state_t* state = XXH3_createState();
    Hash() { XXH3_64bits_reset(state); }
    ~Hash() { XXH3_freeState(state); }
    void add(const void* data, size_t size) { XXH3_64bits_update(state, data, size); }
    template <typename T>
    void add(const std::vector<T>& v)
    {
        uint64_t n = v.size();
        add(&n, sizeof n);
        add(v.data(), v.size() * sizeof(T));
    }
    void add(const std::string& s)
    {
        uint64_t n = s.size();
        add(&n, sizeof n);
        add(s.data(), s.size());
    }
};

}  // namespace

uint64_t charactersHash(std::span<const Character> characters)
{
    Hash h;
    const uint32_t versions[] = {kCrowdPrepareVersion, kLodPreprocessVersion, uint32_t(kPoseSampleRate)};
    h.add(versions, sizeof versions);
    for (const Character& c : characters) {
        h.add(c.name);
        h.add(c.vertices);
        h.add(c.indices);
        h.add(c.skin);
        h.add(c.chart);
        for (const Joint& j : c.joints) {
            h.add(j.name);
            h.add(&j.parent, sizeof j.parent);
            h.add(&j.inverse_bind, sizeof j.inverse_bind);
            h.add(&j.root_parent, sizeof j.root_parent);
            h.add(&j.rest.translation, sizeof j.rest.translation);
            h.add(&j.rest.rotation, sizeof j.rest.rotation);
            h.add(&j.rest.scale, sizeof j.rest.scale);
        }
        for (const Animation& a : c.animations) {
            h.add(a.name);
            h.add(&a.duration, sizeof a.duration);
            for (const AnimationChannel& ch : a.channels) {
                const uint32_t kind[] = {ch.joint, uint32_t(ch.path), uint32_t(ch.interpolation)};
                h.add(kind, sizeof kind);
                h.add(ch.times);
                h.add(ch.values);
            }
        }
        h.add(&c.color, sizeof c.color);
        h.add(&c.walk_speed, sizeof c.walk_speed);
    }
    return XXH3_64bits_digest(h.state);
}

std::filesystem::path crowdCachePath(const std::filesystem::path& dir, uint64_t hash)
{
    return dir / fmt::format("crowd-{:016x}.tcrowd", hash);
}

bool writeCrowdCache(const std::filesystem::path& file, uint64_t hash, const CrowdAssets& assets, std::string& error)
{
    Writer w;
    std::string names;
    for (const std::string& name : assets.names) names += name + '\n';
    w.array(std::span<const char>(names));
    w.array(std::span<const CrowdCharacter>(assets.characters));
    w.array(std::span<const CrowdAnimation>(assets.animations));
    w.array(std::span<const SkinWeights>(assets.skin));
    w.array(std::span<const uint32_t>(assets.chart));
    w.array(std::span<const PoseMatrix>(assets.poses));
    w.array(std::span<const Mesh>(assets.scene.meshes));
    w.array(std::span<const Vertex>(assets.scene.vertices));
    w.array(std::span<const uint32_t>(assets.scene.indices));
    w.array(std::span<const uint32_t>(assets.scene.collapse_to));
    w.array(std::span<const LodStep>(assets.scene.lod_steps));
    CrowdCacheHeader header{kMagic, kCrowdPrepareVersion, uint32_t(sizeof(CrowdCacheHeader)), hash, w.bytes.size(),
                            XXH3_64bits(w.bytes.data(), w.bytes.size())};
    std::filesystem::path temporary = file;
    temporary += fmt::format(".{}.tmp", uint32_t(XXH3_64bits(&header, sizeof header)));
    {
        std::ofstream out(temporary, std::ios::binary | std::ios::trunc);
        out.write(reinterpret_cast<const char*>(&header), sizeof header);
        out.write(reinterpret_cast<const char*>(w.bytes.data()), std::streamsize(w.bytes.size()));
        if (!out) {
            error = "cannot write " + temporary.string();
            std::error_code ec;
            std::filesystem::remove(temporary, ec);
            return false;
        }
    }
    std::error_code ec;
    std::filesystem::rename(temporary, file, ec);
    if (ec) {
        error = ec.message();
        std::filesystem::remove(temporary, ec);
        return false;
    }
    return true;
}

std::optional<CrowdAssets> readCrowdCache(const std::filesystem::path& file, uint64_t hash, std::string& problem)
{
    problem.clear();
    std::error_code ec;
    if (!std::filesystem::exists(file, ec)) return std::nullopt;
    std::ifstream in(file, std::ios::binary);
    CrowdCacheHeader header{};
    if (!in.read(reinterpret_cast<char*>(&header), sizeof header)) {
        problem = "shorter than its header";
        return std::nullopt;
    }
    if (header.magic != kMagic || header.header_bytes != sizeof header) {
        problem = "not a crowd cache";
        return std::nullopt;
    }
    if (header.version != kCrowdPrepareVersion || header.input_hash != hash) {
        problem = "made by another version or from other characters";
        return std::nullopt;
    }
    if (header.payload_bytes > kMaxPayload) {
        problem = "its payload is too large";
        return std::nullopt;
    }
    std::vector<std::byte> payload(header.payload_bytes);
    if (!in.read(reinterpret_cast<char*>(payload.data()), std::streamsize(payload.size())) || in.peek() != EOF) {
        problem = "its size is not what its header says";
        return std::nullopt;
    }
    if (XXH3_64bits(payload.data(), payload.size()) != header.payload_checksum) {
        problem = "its checksum does not match";
        return std::nullopt;
    }
    try {
        Reader r{payload};
        CrowdAssets a;
        std::vector<char> names = r.array<char>("names");
        std::string all(names.begin(), names.end());
        for (size_t begin = 0, end; (end = all.find('\n', begin)) != std::string::npos; begin = end + 1)
            a.names.push_back(all.substr(begin, end - begin));
        a.characters = r.array<CrowdCharacter>("characters");
        a.animations = r.array<CrowdAnimation>("clips");
        a.skin = r.array<SkinWeights>("weights");
        a.chart = r.array<uint32_t>("charts");
        a.poses = r.array<PoseMatrix>("poses");
        a.scene.meshes = r.array<Mesh>("meshes");
        a.scene.vertices = r.array<Vertex>("vertices");
        a.scene.indices = r.array<uint32_t>("indices");
        a.scene.collapse_to = r.array<uint32_t>("collapse");
        a.scene.lod_steps = r.array<LodStep>("LOD steps");
        if (r.at != payload.size()) throw std::runtime_error("it has bytes past its arrays");
        if (a.names.size() != a.characters.size() || a.skin.size() != a.scene.vertices.size() ||
            a.chart.size() != a.scene.vertices.size() || a.scene.meshes.size() != a.characters.size())
            throw std::runtime_error("its arrays do not run parallel");
        for (const Mesh& m : a.scene.meshes)
            if (!rangeInside(m.first_vertex, m.vertex_count, a.scene.vertices.size()) ||
                !rangeInside(m.first_index, m.index_count, a.scene.indices.size()))
                throw std::runtime_error("a mesh lies outside its arrays");
        for (const Mesh& m : a.scene.meshes)
            for (uint64_t i = m.first_index; i < m.first_index + m.index_count; ++i)
                if (a.scene.indices[i] >= m.vertex_count) throw std::runtime_error("an index lies past its mesh's vertices");
        validateLod(a.scene.view(), file.string());
        validateCrowdAssets(a.view(), a.scene.meshes);
        for (size_t c = 0; c < a.characters.size(); ++c)
            if (a.characters[c].mesh != c || a.characters[c].first_skin != a.scene.meshes[c].first_vertex)
                throw std::runtime_error("a character is not its own mesh's");
        return a;
    } catch (const std::exception& e) {
        problem = e.what();
        return std::nullopt;
    }
}

}  // namespace tessera
