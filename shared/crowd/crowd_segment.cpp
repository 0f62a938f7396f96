#include "crowd/crowd_segment.h"

#include <cmath>
#include <cstring>
#include <stdexcept>
#include <type_traits>

#include <fmt/format.h>

#include "util/align.h"

namespace tessera {
namespace {

constexpr uint64_t kMagic = 0x31445743'53455454ull;  // "TTESCWD1"
constexpr uint32_t kVersion = 1;
constexpr size_t kAlign = 64;

static_assert(std::is_trivially_copyable_v<CrowdCharacter> && std::is_trivially_copyable_v<CrowdAnimation> &&
              std::is_trivially_copyable_v<SkinWeights> && std::is_trivially_copyable_v<PoseMatrix> &&
              std::is_trivially_copyable_v<CrowdSpec>);

struct Range {
    uint64_t offset;
    uint64_t count;
};

struct CrowdHeader {
    uint64_t magic;
    uint32_t version;
    uint32_t header_bytes;
    uint64_t total_bytes;
    CrowdSpec spec;
    Range characters, animations, skin, poses;
};
static_assert(std::is_standard_layout_v<CrowdHeader> && std::is_trivially_copyable_v<CrowdHeader>);


struct Layout {
    Range characters, animations, skin, poses;
    size_t total = 0;
};

Layout layoutFor(const CrowdAssetsView& a)
{
    Layout l;
    size_t at = alignUp(sizeof(CrowdHeader), kAlign);
    auto place = [&](size_t count, size_t element) {
        Range r{at, count};
        at = alignUp(at + count * element, kAlign);
        return r;
    };
    l.characters = place(a.characters.size(), sizeof(CrowdCharacter));
    l.animations = place(a.animations.size(), sizeof(CrowdAnimation));
    l.skin = place(a.skin.size(), sizeof(SkinWeights));
    l.poses = place(a.poses.size(), sizeof(PoseMatrix));
    l.total = at;
    return l;
}

template <typename T>
std::span<const T> spanOf(const std::byte* base, size_t bytes, const Range& r, const char* what)
{
    if (r.offset % alignof(T) != 0 || r.offset > bytes || r.count > (bytes - r.offset) / sizeof(T))
        throw std::runtime_error(fmt::format("crowd segment: the {} array does not fit in the {}-byte block", what, bytes));
    return {reinterpret_cast<const T*>(base + r.offset), size_t(r.count)};
}

}  // namespace

size_t crowdSegmentBytes(const CrowdAssetsView& assets) { return layoutFor(assets).total; }

void writeCrowdSegment(void* memory, size_t bytes, const CrowdSpec& spec, const CrowdAssetsView& assets)
{
    Layout l = layoutFor(assets);
    if (bytes < l.total) throw std::logic_error("writeCrowdSegment: block too small");
    auto* base = static_cast<std::byte*>(memory);
    CrowdHeader header{kMagic, kVersion, uint32_t(sizeof(CrowdHeader)), l.total, spec,
                       l.characters, l.animations, l.skin, l.poses};
    std::memcpy(base, &header, sizeof header);
    auto copy = [&](const Range& r, auto span) {
        if (!span.empty()) std::memcpy(base + r.offset, span.data(), span.size_bytes());
    };
    copy(l.characters, assets.characters);
    copy(l.animations, assets.animations);
    copy(l.skin, assets.skin);
    copy(l.poses, assets.poses);
}

MappedCrowd readCrowdSegment(const void* memory, size_t bytes, std::span<const Mesh> meshes)
{
    if (bytes < sizeof(CrowdHeader)) throw std::runtime_error("crowd segment: block smaller than its header");
    const auto* base = static_cast<const std::byte*>(memory);
    CrowdHeader header;
    std::memcpy(&header, base, sizeof header);
    if (header.magic != kMagic || header.version != kVersion || header.header_bytes != sizeof(CrowdHeader))
        throw std::runtime_error("crowd segment: not a Tessera crowd block of this version");
    if (header.total_bytes > bytes)
        throw std::runtime_error(fmt::format("crowd segment: header says {} bytes, block has {}", header.total_bytes, bytes));
    MappedCrowd out;
    out.spec = header.spec;
    const CrowdSpec& s = out.spec;
    if (s.count > kMaxCrowd) throw std::runtime_error(fmt::format("crowd segment: {} instances, more than {}", s.count, kMaxCrowd));
    if (!std::isfinite(s.area_min.x + s.area_min.y + s.area_max.x + s.area_max.y + s.ground_y) || s.area_min.x > s.area_max.x ||
        s.area_min.y > s.area_max.y)
        throw std::runtime_error("crowd segment: the crowd's ground is not a finite rectangle");
    out.assets.characters = spanOf<CrowdCharacter>(base, bytes, header.characters, "character");
    out.assets.animations = spanOf<CrowdAnimation>(base, bytes, header.animations, "clip");
    out.assets.skin = spanOf<SkinWeights>(base, bytes, header.skin, "skin weight");
    out.assets.poses = spanOf<PoseMatrix>(base, bytes, header.poses, "pose");
    if (s.count > 0 && out.assets.characters.empty()) throw std::runtime_error("crowd segment: a crowd without characters");
    validateCrowdAssets(out.assets, meshes);
    return out;
}

}  // namespace tessera
