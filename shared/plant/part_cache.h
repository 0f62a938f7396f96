#pragma once
// Internal to the plant generator: the part catalogue and the triangle budget. A key names a
// part by kind and quantised dimensions, and equal keys share a mesh; the cache builds each mesh
// once, and the placer adds objects until the budget is spent.

#include <array>
#include <cstddef>
#include <cstdint>
#include <initializer_list>
#include <memory>
#include <unordered_map>
#include <vector>

#include <glm/glm.hpp>

#include "plant/part_meshes.h"
#include "plant/plant_common.h"
#include "scene/scene.h"

namespace tessera::plant {

struct PipeClass {
    float radius;
    int bend;    // elbow bend radius, grid steps
    int valve;   // valve length, grid steps
};
inline constexpr std::array<PipeClass, 5> kPipeClasses{{{0.05f, 1, 2}, {0.1f, 1, 3}, {0.15f, 2, 4}, {0.25f, 3, 7}, {0.4f, 5, 10}}};

struct BeamProfile {
    float depth, width;
};
enum Beam : int { kColumnSection, kMainBeam, kSecondaryBeam, kLightSection };
inline constexpr std::array<BeamProfile, 4> kBeams{{{0.36f, 0.3f}, {0.45f, 0.2f}, {0.3f, 0.15f}, {0.2f, 0.12f}}};

enum class Part : uint8_t {
    Spool,     // a: pipe class, b: length (steps), c: flange bits
    Elbow,     // a: pipe class, b: angle (degrees)
    Valve,     // a: pipe class, b: style
    Pump,      // a: pipe class
    Vessel,    // a: radius (steps), b: height (steps), c: roof
    Drum,      // a: radius (steps), b: length (steps), c: exchanger channel
    Sphere,    // a: radius (steps)
    Beam,      // a: profile, b: length (cm)
    Tube,      // a: radius (mm), b: length (cm)
    Box,       // a, b, c: size x, y, z (cm); standing on y=0, centred in x and z
    Grating,   // a: width (steps), b: length (steps)
    Railing,   // a: length (steps)
    Stair,     // a: rise, b: going, c: width (steps)
    Ladder,    // a: height (steps)
    Platform,  // a: inner radius, b: width (steps)
};

struct PartKey {
    Part part;
    int32_t a = 0, b = 0, c = 0;
    bool operator==(const PartKey&) const = default;
};

struct PartKeyHash {
    size_t operator()(const PartKey& k) const
    {
        uint64_t h = splitmix(static_cast<uint64_t>(k.part));
        for (int32_t v : {k.a, k.b, k.c}) h = splitmix(h ^ static_cast<uint32_t>(v));
        return static_cast<size_t>(h);
    }
};

// Builds each part's mesh once; a mesh enters the scene only when its first object is placed, so
// parts that never fit the budget cost nothing.
class PartCache {
public:
    explicit PartCache(Scene& scene) : scene_(scene) {}

    uint32_t find(const PartKey& key);
    uint32_t triangles(uint32_t entry) const { return entries_[entry].triangles; }
    uint32_t mesh(uint32_t entry);

private:
    struct Entry {
        std::unique_ptr<PartMesh> pending;
        uint32_t triangles = 0;
        uint32_t mesh = 0;
    };
    Scene& scene_;
    std::unordered_map<PartKey, uint32_t, PartKeyHash> index_;  // lookups only: never iterated
    std::vector<Entry> entries_;
};

// Adds objects until the target is reached; a part that would overshoot the 10% margin is
// skipped, and the smaller parts after it fill the rest.
class Placer {
public:
    Placer(Scene& scene, PartCache& cache, uint64_t target, uint64_t seed)
        : scene_(scene), cache_(cache), target_(target), limit_(target + target / 10), seed_(seed)
    {
    }

    bool full() const { return triangles_ >= target_; }
    void add(const PartKey& key, const glm::mat4& transform, glm::vec3 colour);

private:
    uint32_t vary(glm::vec3 c) const;

    Scene& scene_;
    PartCache& cache_;
    uint64_t target_, limit_, seed_;
    uint64_t triangles_ = 0;
};

}  // namespace tessera::plant
