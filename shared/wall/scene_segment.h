#pragma once
// The CPU-resident geometry as one flat block of shared memory: the coordinator writes it
// once, every worker maps it read-only and reads the scene straight from it (nothing is
// copied per worker). The block is self-describing and versioned; a reader checks every
// count and offset against the block's size before it trusts a span.

#include <cstddef>
#include <cstdint>
#include <functional>
#include <span>
#include <string>

#include "scene/scene.h"

namespace tessera {

// Bytes needed to hold `scene` (header, name, the geometry and LOD arrays and the object
// hierarchy, each array 64-byte aligned) and `extra_meshes` (the meshes and arrays of a view
// without objects: a crowd's characters). A crowd's instances are not stored: every process
// places them itself.
size_t sceneSegmentBytes(const SceneView& scene, const std::string& name, const SceneView& extra_meshes = {});

// Told of each piece of a scene's arrays once it is in the block, so that a source mapped
// from a file can let its pages go (the block would otherwise be held twice).
using CopiedPiece = std::function<void(std::span<const std::byte>)>;

// Writes `scene` into `memory` (at least sceneSegmentBytes bytes, 64-byte aligned), and after
// its meshes `extra_meshes`' (mesh i of them becomes mesh scene.meshes.size() + i). Both have
// LOD arrays or neither.
void writeSceneSegment(void* memory, size_t bytes, const SceneView& scene, const std::string& name,
                       const CopiedPiece& copied = {}, const SceneView& extra_meshes = {});

struct MappedScene {
    SceneView view;     // spans into the block
    std::string name;
};

// The arrays of a block this process wrote with writeSceneSegment: the header's spans, checked
// to lie inside the block, and nothing else checked (the writer knows its scene).
MappedScene viewSceneSegment(const void* memory, size_t bytes);

// The block's bytes hashed (XXH3): two machines' copies of a scene are the same when it is.
uint64_t sceneSegmentHash(const void* memory, size_t bytes);

// Reads a block written by writeSceneSegment; throws std::runtime_error when the block is
// not one (wrong magic or version), a count or offset does not fit inside it, or the scene
// breaks an invariant (validateScene, validateLod: indices below their vertex counts,
// collapse_to[v] < v, finite positions; validateHierarchy: links in the tree, every object in
// one leaf, boxes that contain what is below them).
MappedScene readSceneSegment(const void* memory, size_t bytes);

}  // namespace tessera
