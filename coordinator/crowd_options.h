#pragma once
// The crowd a command asks for (--crowd COUNT, --characters LIST, --crowd-seed N): its
// characters loaded and prepared, and where it stands.

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "crowd/character.h"
#include "crowd/crowd_assets.h"
#include "crowd/crowd_placement.h"
#include "scene/scene.h"

namespace tessera {

// The characters `list` names, comma-separated: built-in ones by name (biped, quadruped,
// spider, winged, serpent) and glTF files (.gltf, .glb) by path; empty: every built-in one.
// Throws InputError for an unknown name or a bad file.
std::vector<Character> loadCharacters(const std::string& list);

// The characters prepared for the device, with a line of what they are: from the crowd cache
// (cache/crowd_cache.h) in `cache_dir` (empty: the scene cache's default) when it holds them,
// else prepared and written there; `use_cache` false prepares them in memory.
std::shared_ptr<const CrowdAssets> prepareCrowd(const std::string& list, bool use_cache = true,
                                                const std::string& cache_dir = {});

// `count` instances over the ground of `scene`: its bounds' extent in x and z, at its lowest y.
CrowdSpec crowdOver(const SceneView& scene, uint32_t count, uint64_t seed);

}  // namespace tessera
