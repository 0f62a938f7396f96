#include "crowd/crowd_scene.h"

namespace tessera {

CrowdScene::CrowdScene(const SceneView& scene, const CrowdSpec& spec, const CrowdAssetsView& assets)
    : assets_(assets), crowd_(spec, assets)
{
    std::span<const Object> fixed = scene.staticObjects();
    objects_.reserve(fixed.size() + crowd_.size());
    objects_.assign(fixed.begin(), fixed.end());
    objects_.resize(fixed.size() + crowd_.size());
    pose_first_.resize(crowd_.size());
    view_ = scene;
    view_.objects = objects_;
    view_.crowd_objects = crowd_.size();
    place(0);
}

void CrowdScene::place(uint64_t frame)
{
    crowd_.place(frame, std::span<Object>(objects_).last(crowd_.size()), pose_first_);
    frame_ = frame;
}

}  // namespace tessera
