// The part catalogue's meshes and the triangle budget: which builder makes each part, the cache
// that builds each mesh once, and the placer that stops adding objects at the target.

#include "plant/deterministic_fp.h"  // first: see there

#include "plant/part_cache.h"

#include <utility>

namespace tessera::plant {
namespace {

PartMesh buildPart(const PartKey& k)
{
    auto grid = [](int32_t v) { return metres(v); };
    auto cm = [](int32_t v) { return static_cast<float>(v) * 0.01f; };
    switch (k.part) {
    case Part::Spool: return makePipeSpool(kPipeClasses[k.a].radius, grid(k.b), (k.c & 1) != 0, (k.c & 2) != 0);
    case Part::Elbow: return makeElbow(kPipeClasses[k.a].radius, grid(kPipeClasses[k.a].bend), static_cast<float>(k.b));
    case Part::Valve:
        return makeValve(kPipeClasses[k.a].radius, grid(kPipeClasses[k.a].valve), static_cast<ValveStyle>(k.b));
    case Part::Pump: return makePump(kPipeClasses[k.a].radius);
    case Part::Vessel: return makeVerticalVessel(grid(k.a), grid(k.b), static_cast<Roof>(k.c));
    case Part::Drum: return makeHorizontalVessel(grid(k.a), grid(k.b), k.c != 0);
    case Part::Sphere: return makeSphereTank(grid(k.a));
    case Part::Beam: return makeIBeam(kBeams[k.a].depth, kBeams[k.a].width, cm(k.b));
    case Part::Tube: return makeTube(static_cast<float>(k.a) * 0.001f, cm(k.b));
    case Part::Box: return makeBox({-cm(k.a) * 0.5f, 0.0f, -cm(k.c) * 0.5f}, {cm(k.a) * 0.5f, cm(k.b), cm(k.c) * 0.5f});
    case Part::Grating: return makeGrating(grid(k.a), grid(k.b));
    case Part::Railing: return makeRailing(grid(k.a));
    case Part::Stair: return makeStairFlight(grid(k.a), grid(k.b), grid(k.c));
    case Part::Ladder: return makeLadder(grid(k.a));
    case Part::Platform: return makeRingPlatform(grid(k.a), grid(k.b));
    }
    return {};
}

}  // namespace

uint32_t PartCache::find(const PartKey& key)
{
    auto [it, inserted] = index_.try_emplace(key, static_cast<uint32_t>(entries_.size()));
    if (inserted) {
        Entry entry;
        entry.pending = std::make_unique<PartMesh>(buildPart(key));
        entry.triangles = entry.pending->triangleCount();
        entries_.push_back(std::move(entry));
    }
    return it->second;
}

uint32_t PartCache::mesh(uint32_t entry)
{
    Entry& e = entries_[entry];
    if (e.pending) {
        e.mesh = scene_.addMesh(e.pending->vertices, e.pending->indices);
        e.pending.reset();
    }
    return e.mesh;
}

void Placer::add(const PartKey& key, const glm::mat4& transform, glm::vec3 colour)
{
    if (full()) return;
    uint32_t entry = cache_.find(key);
    uint32_t count = cache_.triangles(entry);
    if (triangles_ + count > limit_) return;
    triangles_ += count;
    scene_.addObject(cache_.mesh(entry), transform, vary(colour));
}

// A little per-object variation, from a hash so that it does not disturb the layout's stream.
uint32_t Placer::vary(glm::vec3 c) const
{
    uint64_t h = splitmix(seed_ ^ (scene_.objects.size() * 0x2545f4914f6cdd1dull));
    float f = 0.9f + 0.2f * static_cast<float>(h >> 40) / 16777216.0f;
    return packColor(c.r * f, c.g * f, c.b * f);
}

}  // namespace tessera::plant
