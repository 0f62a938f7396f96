// The procedural plant: a site of process units and tank farms separated by roads.
//
// Each unit is generated in its own local frame from its own random stream, directly into the
// scene, until the triangle budget is reached; then the units are packed into rows (so the site
// is roughly square) and their objects moved into place. Parts are meshes from part_meshes,
// shared through a cache keyed by the part's quantised dimensions.
//
// Pipes live on a 0.25 m grid: equipment nozzles, rack lanes and bend radii are all whole grid
// steps, so every straight length is too and spools of the same class and length share a mesh.
//
// This file is the top level: it builds units until the budget is spent and lays out the site.
// The parts of a unit come from process_unit, tank_farm and the helpers they share.

#include "plant/deterministic_fp.h"  // first: see there

#include "plant/plant.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "plant/part_cache.h"
#include "plant/plant_common.h"
#include "plant/process_unit.h"
#include "plant/tank_farm.h"
#include "plant/unit_parts.h"

namespace tessera {
namespace plant {
namespace {

constexpr uint64_t kMinTriangles = 1000;  // below this the budget cannot be met with whole parts

struct UnitPlan {
    float width = 0, depth = 0;  // metres
    size_t first_object = 0, end_object = 0;
};

UnitPlan buildUnit(Placer& placer, uint64_t seed)
{
    Rng rng(seed);
    Unit u{placer, rng, rng.pick(kSteelColours)};
    if (rng.chance(0.22)) buildTankFarm(u);
    else buildProcessUnit(u);
    return {metres(u.width), metres(u.depth)};
}

struct Packing {
    std::vector<glm::vec2> origins;  // each unit's corner
    glm::vec2 size{0.0f};
    float aspect() const { return std::max(size.x / size.y, size.y / size.x); }
};

// Units left to right in rows no wider than row_width, roads between them, the odd empty lot.
Packing packRows(const std::vector<UnitPlan>& units, float row_width, Rng rng)
{
    Packing packing;
    float x = 0.0f, z = 0.0f, row_depth = 0.0f;
    for (const UnitPlan& u : units) {
        if (rng.chance(0.08)) x += kBayMetres * static_cast<float>(rng.range(4, 8));  // an empty lot
        if (x > 0.0f && x + u.width > row_width) {
            z += row_depth + kRoad;
            x = row_depth = 0.0f;
        }
        packing.origins.push_back({x, z});
        packing.size.x = std::max(packing.size.x, x + u.width);
        x += u.width + kRoad;
        row_depth = std::max(row_depth, u.depth);
    }
    packing.size.y = z + row_depth;
    return packing;
}

// Packs the units into a roughly square site centred on the origin and moves every object into
// place. Rows come out deeper than their units on average, so the row width is refined a few
// times from the square root of the total area.
void layOutSite(Scene& scene, const std::vector<UnitPlan>& units, const Rng& rng)
{
    double area = 0.0;
    float widest = 0.0f;
    for (const UnitPlan& u : units) {
        area += static_cast<double>(u.width + kRoad) * static_cast<double>(u.depth + kRoad);
        widest = std::max(widest, u.width);
    }
    float row_width = std::max(widest, static_cast<float>(std::sqrt(area)));
    Packing best = packRows(units, row_width, rng);
    for (int attempt = 0; attempt < 6; ++attempt) {
        Packing p = packRows(units, row_width, rng);
        if (p.aspect() < best.aspect()) best = p;
        row_width = std::max(widest, row_width * std::sqrt(p.size.y / p.size.x));
    }
    glm::vec2 centre = glm::round(best.size * 0.5f);
    for (size_t i = 0; i < units.size(); ++i) {
        glm::vec2 offset = best.origins[i] - centre;
        for (size_t o = units[i].first_object; o < units[i].end_object; ++o) {
            Object& object = scene.objects[o];
            object.transform[3] += glm::vec4(offset.x, 0.0f, offset.y, 0.0f);
            object.world_bounds = transformAabb(object.transform, scene.meshes[object.mesh].bounds);
        }
    }
}

}  // namespace
}  // namespace plant

Scene generatePlant(const PlantParams& params)
{
    Scene scene;
    scene.name = "plant:" + std::to_string(params.triangles) + ":" + std::to_string(params.seed);
    uint64_t target = std::max(params.triangles, plant::kMinTriangles);
    scene.objects.reserve(static_cast<size_t>(target / 400));  // parts average a few hundred triangles
    plant::PartCache cache(scene);
    plant::Placer placer(scene, cache, target, params.seed);
    std::vector<plant::UnitPlan> units;
    while (!placer.full()) {
        size_t first = scene.objects.size();
        plant::UnitPlan plan = plant::buildUnit(placer, plant::splitmix(params.seed * 0x100000001b3ull + units.size()));
        plan.first_object = first;
        plan.end_object = scene.objects.size();
        if (plan.end_object == first) break;  // nothing fits any more
        units.push_back(plan);
    }
    plant::layOutSite(scene, units, plant::Rng(plant::splitmix(params.seed ^ 0x5173ull)));
    return scene;
}

}  // namespace tessera
