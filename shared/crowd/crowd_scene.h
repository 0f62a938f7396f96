#pragma once
// A scene with a crowd: the static scene's objects followed by the crowd's instances, placed
// anew for each frame (crowd/crowd_placement.h). What the coordinator selects LODs on and what a
// worker draws: both place frame f's instances themselves, from the crowd's spec and f alone,
// and get the same objects bit for bit. The static objects are copied once (the instances must
// follow them in one array); at millions of static objects that costs their size once per
// process that draws a crowd.

#include <cstdint>
#include <span>
#include <vector>

#include "crowd/crowd_assets.h"
#include "crowd/crowd_placement.h"
#include "scene/scene.h"

namespace tessera {

class CrowdScene {
public:
    // `scene` (without a crowd) and `assets` (characters' meshes indexing scene.meshes) must
    // outlive this; the instances are placed at frame 0.
    CrowdScene(const SceneView& scene, const CrowdSpec& spec, const CrowdAssetsView& assets);
    CrowdScene(const CrowdScene&) = delete;
    CrowdScene& operator=(const CrowdScene&) = delete;

    // Places the instances at `frame` (views and spans handed out stay valid).
    void place(uint64_t frame);
    uint64_t frame() const { return frame_; }

    // The scene with the instances after its static objects (crowd_objects of them).
    const SceneView& view() const { return view_; }
    // Per instance: its first pose matrix at the placed frame.
    std::span<const uint32_t> poseFirst() const { return pose_first_; }
    const CrowdAssetsView& assets() const { return assets_; }
    const Crowd& crowd() const { return crowd_; }

private:
    CrowdAssetsView assets_;
    Crowd crowd_;
    std::vector<Object> objects_;
    std::vector<uint32_t> pose_first_;
    SceneView view_;
    uint64_t frame_ = 0;
};

}  // namespace tessera
