#pragma once
// The scene as a wall run holds it: a shared-memory segment that this machine's workers map
// (and that an MPI run shares with the other machines), the crowd's segment when there is
// one, and the LOD selection made from it once a frame for every worker.

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "crowd/crowd_scene.h"
#include "lod/lod_selection.h"
#include "transport/shared_segment.h"
#include "util/thread_pool.h"
#include "transport/transport.h"
#include "wall/published_selection.h"
#include "wall/scene_segment.h"
#include "wall/trace_segment.h"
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

    // Frame f's LOD selection at `camera` on the wall's screen (the crowd placed for f) into
    // slot f % 2 of `block`, once: a frame run again after a fault keeps its slot. Returns how
    // long it took in ms, or nothing when the slot held frame f already.
    std::optional<double> publish(uint64_t frame, const Camera& camera, PublishedSelection& block);

private:
    const WallRunOptions& options_;
    std::optional<SharedSegment> scene_;
    std::optional<SharedSegment> crowd_segment_;
    std::vector<CrowdCharacter> crowd_characters_;  // their meshes the scene segment's
    std::unique_ptr<CrowdScene> crowd_scene_;
    SceneView view_;
    std::optional<ThreadPool> pool_;
    LodSelection lod_;
    uint64_t slot_frame_[2] = {UINT64_MAX, UINT64_MAX};  // the frame each selection slot holds
};

// The coordinator's part of frame f between publishing it and collecting its reports: the
// camera barrier, frame f + 1's selection while the workers draw f (`select_next`; every
// worker is past the camera barrier, so done with the slot it overwrites), the display
// barrier. `traced`: each wait on the trace's timeline.
void coordinatorFrameWaits(Transport& transport, uint64_t frame, const std::function<void()>& select_next,
                           const std::function<void(TraceStep, int64_t begin_ns)>& traced);

}  // namespace tessera
