#pragma once
// The scene as a wall run holds it: a shared-memory segment that this machine's workers map
// (and that an MPI run shares with the other machines), the crowd's segment when there is
// one, and the LOD selection made from it once a frame for every worker.

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "crowd/crowd_scene.h"
#include "lod/lod_selection.h"
#include "transport/shared_segment.h"
#include "util/thread_pool.h"
#include "wall/scene_segment.h"
#include "wall_run.h"

namespace tessera {

class WallScene {
public:
    // Copies `scene` (and options.crowd's characters after it) into segments `owner` creates;
    // `copied` is told of each piece once it is in (a mapped cache lets its pages go).
    WallScene(const WallRunOptions& options, const SceneView& scene, const std::string& scene_name, const CopiedPiece& copied,
              SegmentOwner& owner);

    const SharedSegment& sceneSegment() const { return *scene_; }
    const SharedSegment* crowdSegment() const { return crowd_segment_ ? &*crowd_segment_ : nullptr; }
    // The segment's scene, with the crowd placed after its objects when there is one.
    const SceneView& view() const { return view_; }

    // Frame f's LOD selection at `camera` on the wall's screen (the crowd placed for f).
    void select(uint64_t frame, const Camera& camera, LodSelection& lod);

private:
    const WallRunOptions& options_;
    std::optional<SharedSegment> scene_;
    std::optional<SharedSegment> crowd_segment_;
    std::vector<CrowdCharacter> crowd_characters_;  // their meshes the scene segment's
    std::unique_ptr<CrowdScene> crowd_scene_;
    SceneView view_;
    std::optional<ThreadPool> pool_;
};

}  // namespace tessera
