#pragma once
// Where every instance of a crowd is, and what it plays, at frame f (dissertation ch. 5.2;
// the paths and their parameters are ours, the dissertation does not give its own).
//
// Each instance's constants come from the crowd's seed and its index alone (its character,
// clip, phase, speed, size, tint and path), and its state at frame f from those and f alone:
// every run and every process of a run (the coordinator selecting LODs, each worker drawing
// its region) computes the same crowd without anything being sent. A walker goes round a circle
// of its own at its character's walk speed (scaled with its size and rate), facing where it
// goes; an idler stands, facing a direction of its own, playing its idle clip.

#include <cstdint>
#include <span>
#include <vector>

#include <glm/glm.hpp>

#include "crowd/crowd_assets.h"
#include "scene/scene.h"

namespace tessera {

inline constexpr double kCrowdFrameSeconds = 1.0 / 30.0;  // animation time per frame
inline constexpr uint32_t kMaxCrowd = 1'000'000;

struct CrowdSpec {
    uint32_t count = 0;
    uint64_t seed = 1;
    // The ground it stands on: x in [area_min.x, area_max.x], z in [area_min.y, area_max.y],
    // at height ground_y.
    glm::vec2 area_min{-50.0f}, area_max{50.0f};
    float ground_y = 0.0f;
};

// What one instance is, fixed for the run.
struct InstancePlan {
    uint32_t character = 0;  // into the assets' characters
    uint32_t clip = 0;       // into the assets' animations
    bool walking = false;
    float phase = 0.0f;      // seconds into its clip at frame 0
    float rate = 1.0f;       // clip seconds per second
    float scale = 1.0f;      // mesh units -> world units
    glm::vec2 centre{0.0f};  // a walker's circle, or where an idler stands
    float radius = 0.0f;
    float angle = 0.0f;      // a walker's angle on its circle at frame 0, an idler's heading
    float angular_speed = 0.0f;  // radians per second, signed
    uint32_t color = 0;
};

class Crowd {
public:
    // Plans spec.count instances over `assets`' characters (not empty), in turn by index so that
    // every character is used evenly.
    Crowd(const CrowdSpec& spec, const CrowdAssetsView& assets);

    uint32_t size() const { return uint32_t(plans_.size()); }
    const InstancePlan& plan(uint32_t instance) const { return plans_[instance]; }
    const CrowdSpec& spec() const { return spec_; }

    // Instance i at frame `frame`: objects[i] (transform, world bounds, mesh, colour) and the
    // first pose matrix it is skinned with, pose_first[i]. Both spans size() long.
    void place(uint64_t frame, std::span<Object> objects, std::span<uint32_t> pose_first) const;
    // The mesh-to-world transform of instance i at `frame`, and its clip's time then.
    glm::mat4 transformAt(uint32_t instance, uint64_t frame) const;
    double clipTime(uint32_t instance, uint64_t frame) const;

private:
    CrowdSpec spec_;
    CrowdAssetsView assets_;
    std::vector<InstancePlan> plans_;
};

}  // namespace tessera
