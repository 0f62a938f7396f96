#pragma once
// A crowd in shared memory: the coordinator writes it once, after the scene segment (whose meshes
// hold the characters' LOD arrays, wall/scene_segment.h); every worker maps it read-only and
// checks it against the scene before use. It holds the crowd's spec, from which each process
// places the instances of every frame itself (crowd/crowd_placement.h), and the prepared
// characters' tables, skin weights and pose blocks (crowd/crowd_assets.h), which a worker
// uploads to its device once.

#include <cstddef>
#include <span>

#include "crowd/crowd_assets.h"
#include "crowd/crowd_placement.h"
#include "scene/scene.h"

namespace tessera {

// Bytes the block of `assets` needs.
size_t crowdSegmentBytes(const CrowdAssetsView& assets);

// Writes spec and assets (their characters' meshes already the scene segment's indices) into
// `memory` (at least crowdSegmentBytes bytes, 64-byte aligned).
void writeCrowdSegment(void* memory, size_t bytes, const CrowdSpec& spec, const CrowdAssetsView& assets);

struct MappedCrowd {
    CrowdSpec spec;
    CrowdAssetsView assets;  // spans into the block
};

// Reads a block written by writeCrowdSegment, checked: magic and version, every array inside the
// block, a count within kMaxCrowd, a finite area, and the assets against the scene's `meshes`
// (validateCrowdAssets). Throws std::runtime_error naming the problem.
MappedCrowd readCrowdSegment(const void* memory, size_t bytes, std::span<const Mesh> meshes);

}  // namespace tessera
