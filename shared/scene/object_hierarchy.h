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
//
// Far-field proxies (lod/far_field.h): an inner node may name one object that stands for its
// whole subtree. Proxies are objects like any other, so that they stream and draw as objects
// do, but they come after every copy's block: the scene's objects are the copies' blocks, then
// block_proxies proxies per copy, copy by copy. No leaf lists a proxy.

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
    // 1 + the index of its proxy among the block's proxies; 0: none. Proxied nodes number
    // their proxies 1, 2, ... in node order.
    uint32_t proxy = 0;
    bool leaf() const { return count != 0; }
};
static_assert(sizeof(HierarchyNode) == 40);

inline constexpr uint32_t kHierarchyLeafObjects = 8;  // at most, per leaf

struct HierarchyView {
    std::span<const HierarchyNode> nodes;  // empty: no hierarchy
    std::span<const uint32_t> slots;
    std::span<const glm::vec3> copy_offsets;  // one per copy; a scene that is not replicated has one, zero
    uint32_t block_objects = 0;
    uint32_t block_proxies = 0;  // proxies per copy
    bool empty() const { return nodes.empty(); }
    uint64_t copies() const { return copy_offsets.size(); }
    // The objects the leaves list, of every copy: the scene's objects before the proxies.
    uint64_t placedObjects() const { return uint64_t(block_objects) * copies(); }
    // Whether the hierarchy describes a scene of `objects` objects.
    bool covers(uint64_t objects) const { return !empty() && (uint64_t(block_objects) + block_proxies) * copies() == objects; }
    // The scene index of the proxy of `node` (node.proxy != 0) in copy `copy`.
    uint32_t proxyObject(uint32_t copy, const HierarchyNode& node) const
    {
        return uint32_t(placedObjects() + uint64_t(copy) * block_proxies + node.proxy - 1);
    }
};

struct ObjectHierarchy {
    std::vector<HierarchyNode> nodes;
    std::vector<uint32_t> slots;
    std::vector<glm::vec3> copy_offsets{glm::vec3(0.0f)};
    uint32_t block_objects = 0;
    uint32_t block_proxies = 0;
    HierarchyView view() const { return {nodes, slots, copy_offsets, block_objects, block_proxies}; }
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

// A node a walk reaches: the node, its box moved to its copy, the copy, the pool's thread
// index, and a value the walk carries from a node to its children (`enter` may change it on
// the way down; it starts at +infinity).
struct NodeVisit {
    const HierarchyNode& node;
    Aabb box;
    uint32_t copy;
    uint32_t thread;
    float carried;
};

// Calls visit(object, thread, carried) (the object's index in the whole scene; the pool's
// thread index; what the walk carried down to its leaf) for every object below the nodes that
// do not lie wholly outside one clip plane of `view_projection` and that `enter`, if given,
// accepts: it may refuse a subtree for reasons of its own (one whose objects are all too small
// on screen). The margin of the frustum test keeps rounding from skipping an object in view,
// as long as "in view" rejects only boxes whose corners all lie outside one plane (as
// projectBox does). Subtrees wholly inside the frustum are not tested again. Runs on the
// pool's threads, each object at most once; `progress`, if given, after each subtree.
void visitObjectsInView(const HierarchyView& hierarchy, const glm::mat4& view_projection, ThreadPool& pool,
                        const std::function<bool(NodeVisit&)>& enter,
                        const std::function<void(uint32_t, uint32_t, float)>& visit, const std::function<void()>& progress = {});

// Sets accepted[i] (one byte per object of the whole scene) to whether the per-object test
// `visible(i)` accepts object i, calling it only for the placed objects visitObjectsInView
// reaches.
void markVisibleObjects(const HierarchyView& hierarchy, std::span<const Object> objects, const glm::mat4& view_projection,
                        ThreadPool& pool, const std::function<bool(uint32_t)>& visible, std::span<uint8_t> accepted,
                        const std::function<void()>& progress = {});

}  // namespace tessera
