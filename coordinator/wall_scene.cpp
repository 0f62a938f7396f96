#include "wall_scene.h"

#include <algorithm>
#include <thread>

#include <spdlog/spdlog.h>

#include "crowd/crowd_segment.h"
#include "interrupt_signals.h"
#include "util/process_memory.h"
#include "util/time.h"

namespace tessera {

WallScene::WallScene(const WallRunOptions& options, const SceneView& scene, const std::string& scene_name, const CopiedPiece& copied,
                     SegmentOwner& owner)
    : options_(options)
{
    const auto level = options.quiet_start ? spdlog::level::debug : spdlog::level::info;
    auto start = SteadyClock::now();
    const SceneView characters = options.crowd ? options.crowd->scene.view() : SceneView{};
    size_t bytes = sceneSegmentBytes(scene, scene_name, characters);
    std::string name = uniqueSegmentName("scene");
    scene_.emplace(owner.create(name, bytes));
    double reserve_s = secondsSince(start);
    writeSceneSegment(scene_->data(), scene_->size(), scene, scene_name, copied, characters);
    spdlog::log(level, "scene in shared memory: {:.1f} MiB ({}) in {:.2f} s (reserved in {:.2f} s); {}", double(bytes) / (1 << 20), name,
                secondsSince(start), reserve_s, describeMemory(processMemory()));
    if (options.crowd) {
        // The crowd's spec and characters, their meshes the scene segment's (after the scene's own).
        crowd_characters_ = options.crowd->characters;
        for (CrowdCharacter& c : crowd_characters_) c.mesh += uint32_t(scene.meshes.size());
        CrowdAssetsView assets = options.crowd->view();
        assets.characters = crowd_characters_;
        size_t crowd_bytes = crowdSegmentBytes(assets);
        std::string crowd_name = uniqueSegmentName("crowd");
        crowd_segment_.emplace(owner.create(crowd_name, crowd_bytes));
        writeCrowdSegment(crowd_segment_->data(), crowd_segment_->size(), options.crowd_spec, assets);
        const MappedScene segment = viewSceneSegment(scene_->data(), scene_->size());
        crowd_scene_ = std::make_unique<CrowdScene>(segment.view, options.crowd_spec, assets);
        spdlog::log(level, "crowd of {} instances of {} characters; {:.1f} MiB of weights and poses ({})", options.crowd_spec.count,
                    crowd_characters_.size(), double(crowd_bytes) / (1 << 20), crowd_name);
    }
    view_ = crowd_scene_ ? crowd_scene_->view() : viewSceneSegment(scene_->data(), scene_->size()).view;
    withInterruptSignalsBlocked([this] { pool_.emplace(std::max(1u, std::thread::hardware_concurrency())); });
}

std::optional<double> WallScene::publish(uint64_t frame, const Camera& camera, PublishedSelection& block)
{
    if (slot_frame_[frame % 2] == frame) return std::nullopt;
    auto start = SteadyClock::now();
    if (crowd_scene_) crowd_scene_->place(frame);  // view_ holds its objects
    selectLod(view_, camera, options_.layout.screenWidth(), options_.layout.screenHeight(), options_.triangle_budget, *pool_, lod_,
              options_.max_error_pixels);
    block.publish(frame, lod_);
    slot_frame_[frame % 2] = frame;
    return msSince(start);
}

void coordinatorFrameWaits(Transport& transport, uint64_t frame, const std::function<void()>& select_next,
                           const std::function<void(TraceStep, int64_t begin_ns)>& traced)
{
    int64_t wait_begin = steadyNs();
    transport.barrier(SyncPoint::Camera, frame);
    traced(TraceStep::CoordinatorCameraWait, wait_begin);
    select_next();
    wait_begin = steadyNs();
    transport.barrier(SyncPoint::Display, frame);
    traced(TraceStep::CoordinatorDisplayWait, wait_begin);
}

}  // namespace tessera
