#pragma once
// A bounding-volume hierarchy over a scene's objects, so that per-frame work on objects
// (frustum culling, footprints, LOD selection) skips what cannot be seen instead of testing
// every object.
//
// The hierarchy is built over one block of objects. A scene replicated as an array of copies
// (scene/replicate.h) keeps the block's hierarchy once and a translation per copy: copy k holds
// objects [k * block_objects, (k + 1) * block_objects), in the block's order, each moved by
// copy_offsets[k]. A replication therefore costs no rebuild and no memory per copy beyond its
// offset.
//
// Nodes are flat (offsets, not pointers, like the rest of the scene): node 0 is the root; an
// inner node's two children are nodes[first] and nodes[first + 1]; a leaf lists `count`
// objects at slots[first ...] (object indices within the block, ascending).

#include <cstdint>
#include <functional>
#include <span>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "scene/aabb.h"
#include "util/thread_pool.h"

namespace tessera {

struct Object;

struct HierarchyNode {
    Aabb bounds;         // of every object below it, in the block's (copy 0's) world space
    uint32_t first = 0;  // inner: first child; leaf: first slot
    uint32_t count = 0;  // inner: 0; leaf: objects in it
    // The largest diagonal of an object's box below it: with the box's nearest depth, a bound
    // on how large any of them is on screen, so walks that want only large objects stop at
    // subtrees of small ones however far those spread.
    float largest_diagonal = 0.0f;
    uint32_t reserved = 0;
    bool leaf() const { return count != 0; }
};
static_assert(sizeof(HierarchyNode) == 40);

inline constexpr uint32_t kHierarchyLeafObjects = 8;  // at most, per leaf

struct HierarchyView {
    std::span<const HierarchyNode> nodes;  // empty: no hierarchy
    std::span<const uint32_t> slots;
    std::span<const glm::vec3> copy_offsets;  // one per copy; a scene that is not replicated has one, zero
    uint32_t block_objects = 0;
    bool empty() const { return nodes.empty(); }
};

struct ObjectHierarchy {
    std::vector<HierarchyNode> nodes;
    std::vector<uint32_t> slots;
    std::vector<glm::vec3> copy_offsets{glm::vec3(0.0f)};
    uint32_t block_objects = 0;
    HierarchyView view() const { return {nodes, slots, copy_offsets, block_objects}; }
};

// Builds the hierarchy of `objects` (their world bounds) by median splits along the longest
// axis of the objects' centres, down to leaves of at most kHierarchyLeafObjects. The same input
// gives the same hierarchy. O(n log n).
ObjectHierarchy buildObjectHierarchy(std::span<const Object> objects);

// Checks what every reader relies on: the tree's links in range and acyclic (children after
// their parent), every block object in exactly one leaf, slots ascending within a leaf, each
// node's box containing its children's and its objects' boxes, and copies that fit `objects`.
// Throws InputError naming `source`.
void validateHierarchy(const HierarchyView& hierarchy, std::span<const Object> objects, const std::string& source);

// Sets accepted[i] (one byte per object of the whole scene) to whether the per-object test
// `visible(i)` accepts object i, calling it only for objects in subtrees that do not lie wholly
// outside one clip plane of `view_projection`. The margin of that test keeps rounding from
// skipping an object `visible` would accept, as long as `visible` rejects only boxes whose
// corners all lie outside one plane (as projectBox does). `visible` runs on the pool's threads,
// each object at most once; so does `progress`, if given, after each subtree it walks.
// Calls visit(object, thread) (the object's index in the whole scene; the pool's thread
// index) for every object below the nodes that do not lie wholly outside one clip plane of
// `view_projection` (with the margin above) and that `enter`, if given, accepts: it sees the
// node and its box moved to its copy, and may refuse a subtree for reasons of its own (one
// whose objects are all too small on screen). Each object at most once; `progress`, if given, after each subtree.
void visitObjectsInView(const HierarchyView& hierarchy, const glm::mat4& view_projection, ThreadPool& pool,
                        const std::function<bool(const HierarchyNode&, const Aabb&)>& enter,
                        const std::function<void(uint32_t, uint32_t)>& visit, const std::function<void()>& progress = {});

void markVisibleObjects(const HierarchyView& hierarchy, std::span<const Object> objects, const glm::mat4& view_projection,
                        ThreadPool& pool, const std::function<bool(uint32_t)>& visible, std::span<uint8_t> accepted,
                        const std::function<void()>& progress = {});

}  // namespace tessera
