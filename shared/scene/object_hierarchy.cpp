#include "scene/object_hierarchy.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <numeric>

#include "scene/scene.h"
#include "util/error.h"

namespace tessera {

namespace {

struct Builder {
    std::span<const Object> objects;
    std::vector<uint32_t> order;  // object indices, partitioned as the tree is built
    ObjectHierarchy out;

    glm::vec3 centre(uint32_t o) const { return objects[o].world_bounds.center(); }

    // Fills node `at` with objects order[begin, end).
    void build(uint32_t at, uint32_t begin, uint32_t end)
    {
        Aabb box, centres;
        float largest = 0.0f;
        for (uint32_t i = begin; i < end; ++i) {
            box.extend(objects[order[i]].world_bounds);
            centres.extend(centre(order[i]));
            largest = std::max(largest, objects[order[i]].world_bounds.diagonal());
        }
        out.nodes[at].bounds = box;
        out.nodes[at].largest_diagonal = largest;
        if (end - begin <= kHierarchyLeafObjects) {
            std::sort(order.begin() + begin, order.begin() + end);
            out.nodes[at].first = uint32_t(out.slots.size());
            out.nodes[at].count = end - begin;
            out.slots.insert(out.slots.end(), order.begin() + begin, order.begin() + end);
            return;
        }
        glm::vec3 size = centres.size();
        int axis = size.x >= size.y && size.x >= size.z ? 0 : (size.y >= size.z ? 1 : 2);
        uint32_t mid = begin + (end - begin) / 2;
        // Ties by object index: the same input always splits the same way.
        std::nth_element(order.begin() + begin, order.begin() + mid, order.begin() + end, [&](uint32_t a, uint32_t b) {
            float ca = centre(a)[axis], cb = centre(b)[axis];
            return ca < cb || (ca == cb && a < b);
        });
        uint32_t child = uint32_t(out.nodes.size());
        out.nodes.resize(out.nodes.size() + 2);
        out.nodes[at].first = child;
        out.nodes[at].count = 0;
        build(child, begin, mid);
        build(child + 1, mid, end);
    }
};

// Where `box` lies against the view frustum, by margins that cover rounding: Outside when
// every corner lies outside one clip plane, Inside when every corner lies inside all of them
// (so every box within it does too, and its subtree needs no more tests).
enum class Frustum { Outside, Straddles, Inside };

Frustum classify(const Aabb& box, const glm::mat4& vp)
{
    int left = 0, right = 0, above = 0, below = 0, behind = 0, inside = 0;
    for (int c = 0; c < 8; ++c) {
        glm::vec3 p((c & 1) ? box.max.x : box.min.x, (c & 2) ? box.max.y : box.min.y, (c & 4) ? box.max.z : box.min.z);
        glm::vec4 clip = vp * glm::vec4(p, 1.0f);
        float margin = 1e-4f * (std::abs(clip.x) + std::abs(clip.y) + std::abs(clip.w)) + 1e-6f;
        left += clip.x < -clip.w - margin;
        right += clip.x > clip.w + margin;
        above += clip.y < -clip.w - margin;
        below += clip.y > clip.w + margin;
        behind += clip.w < 1e-6f - margin;
        inside += clip.x > -clip.w + margin && clip.x < clip.w - margin && clip.y > -clip.w + margin &&
                  clip.y < clip.w - margin && clip.w > 1e-6f + 2.0f * margin;
    }
    if (left == 8 || right == 8 || above == 8 || below == 8 || behind == 8) return Frustum::Outside;
    return inside == 8 ? Frustum::Inside : Frustum::Straddles;
}

Aabb shifted(const Aabb& box, const glm::vec3& offset) { return {box.min + offset, box.max + offset}; }

}  // namespace

ObjectHierarchy buildObjectHierarchy(std::span<const Object> objects)
{
    Builder b{objects, {}, {}};
    b.out.block_objects = uint32_t(objects.size());
    if (objects.empty()) return b.out;
    b.order.resize(objects.size());
    std::iota(b.order.begin(), b.order.end(), 0u);
    b.out.nodes.reserve(2 * objects.size() / kHierarchyLeafObjects * 2 + 1);
    b.out.slots.reserve(objects.size());
    b.out.nodes.resize(1);
    b.build(0, 0, uint32_t(objects.size()));
    return std::move(b.out);
}

void validateHierarchy(const HierarchyView& h, std::span<const Object> objects, const std::string& source)
{
    if (h.empty()) return;
    const uint64_t copies = h.copy_offsets.size();
    if (copies == 0 || !h.covers(objects.size()))
        failInput("{}: the hierarchy's {} copies of {} objects and {} proxies do not make the scene's {}", source, copies,
                  h.block_objects, h.block_proxies, objects.size());
    if (h.slots.size() != h.block_objects) failInput("{}: the hierarchy lists {} objects of {}", source, h.slots.size(), h.block_objects);
    for (const glm::vec3& o : h.copy_offsets)
        if (!std::isfinite(o.x) || !std::isfinite(o.y) || !std::isfinite(o.z)) failInput("{}: a copy offset is not finite", source);
    uint32_t proxies = 0;
    for (size_t n = 0; n < h.nodes.size(); ++n) {
        const HierarchyNode& node = h.nodes[n];
        if (!std::isfinite(node.largest_diagonal)) failInput("{}: a hierarchy node's largest diagonal is not finite", source);
        if (node.proxy == 0) continue;
        if (node.leaf() || node.proxy != ++proxies || proxies > h.block_proxies)
            failInput("{}: hierarchy node {} names proxy {} out of order or out of range", source, n, node.proxy);
        // A proxy draws within its node's box: the walk measures its size by the node's.
        const Aabb& box = objects[h.proxyObject(0, node)].world_bounds;
        if (glm::any(glm::lessThan(box.min, node.bounds.min)) || glm::any(glm::greaterThan(box.max, node.bounds.max)))
            failInput("{}: hierarchy node {} does not contain its proxy", source, n);
    }
    if (proxies != h.block_proxies) failInput("{}: the hierarchy names {} proxies of {}", source, proxies, h.block_proxies);
    std::vector<uint8_t> seen(h.block_objects, 0);
    for (size_t n = 0; n < h.nodes.size(); ++n) {
        const HierarchyNode& node = h.nodes[n];
        if (node.leaf()) {
            if (!rangeInside(node.first, node.count, h.slots.size())) failInput("{}: hierarchy leaf {} lies outside the slots", source, n);
            for (uint32_t i = node.first; i < node.first + node.count; ++i) {
                uint32_t o = h.slots[i];
                if (o >= h.block_objects || seen[o]++ || (i > node.first && h.slots[i - 1] >= o))
                    failInput("{}: hierarchy leaf {} lists object {} out of order, twice or out of range", source, n, o);
                const Aabb& box = objects[o].world_bounds;
                if (glm::any(glm::lessThan(box.min, node.bounds.min)) || glm::any(glm::greaterThan(box.max, node.bounds.max)) ||
                    !(box.diagonal() <= node.largest_diagonal))
                    failInput("{}: hierarchy node {} does not contain object {}", source, n, o);
            }
        } else {
            if (node.first <= n || uint64_t(node.first) + 2 > h.nodes.size())
                failInput("{}: hierarchy node {} has children outside the tree", source, n);
            for (uint32_t c = node.first; c < node.first + 2; ++c) {
                const Aabb& box = h.nodes[c].bounds;
                if (glm::any(glm::lessThan(box.min, node.bounds.min)) || glm::any(glm::greaterThan(box.max, node.bounds.max)) ||
                    !(h.nodes[c].largest_diagonal <= node.largest_diagonal))
                    failInput("{}: hierarchy node {} does not contain its child {}", source, n, c);
            }
        }
    }
    if (std::count(seen.begin(), seen.end(), uint8_t(1)) != h.block_objects)
        failInput("{}: the hierarchy's leaves miss some objects", source);
}

void visitObjectsInView(const HierarchyView& h, const glm::mat4& vp, ThreadPool& pool, const std::function<bool(NodeVisit&)>& enter,
                        const std::function<void(uint32_t, uint32_t, float)>& visit, const std::function<void()>& progress)
{
    if (h.empty()) return;
    // A node to walk into, whether it lies wholly inside the frustum, and what the walk carries.
    struct Item {
        uint32_t copy, node;
        bool inside;
        float carried;
    };
    auto wanted = [&](const Item& parent, uint32_t node, uint32_t thread, std::vector<Item>& into) {
        Aabb box = shifted(h.nodes[node].bounds, h.copy_offsets[parent.copy]);
        Frustum where = parent.inside ? Frustum::Inside : classify(box, vp);
        if (where == Frustum::Outside) return;
        NodeVisit at{h.nodes[node], box, parent.copy, thread, parent.carried};
        if (!enter || enter(at)) into.push_back({parent.copy, node, where == Frustum::Inside, at.carried});
    };
    // Work items: (copy, node) pairs a few levels down, enough to keep every thread busy. This
    // part runs on the calling thread, as thread 0, while no other thread works.
    std::vector<Item> items, next;
    constexpr float kNothing = std::numeric_limits<float>::infinity();
    for (uint32_t k = 0; k < h.copy_offsets.size(); ++k) wanted({k, 0, false, kNothing}, 0, 0, items);
    while (items.size() < 16 * size_t(pool.size()) && !items.empty()) {
        next.clear();
        bool split = false;
        for (const Item& item : items) {
            const HierarchyNode& node = h.nodes[item.node];
            if (node.leaf()) {
                next.push_back(item);
                continue;
            }
            split = true;
            for (uint32_t c = node.first; c < node.first + 2; ++c) wanted(item, c, 0, next);
        }
        items.swap(next);
        if (!split) break;
    }
    if (items.empty()) return;
    pool.parallelFor(items.size(), 1, [&](size_t begin, size_t end, uint32_t thread) {
        std::vector<Item> stack;
        for (size_t i = begin; i < end; ++i) {
            const uint32_t base = items[i].copy * h.block_objects;
            stack.assign(1, items[i]);
            while (!stack.empty()) {
                Item item = stack.back();
                stack.pop_back();
                const HierarchyNode& node = h.nodes[item.node];
                if (node.leaf()) {
                    for (uint32_t s = node.first; s < node.first + node.count; ++s) visit(base + h.slots[s], thread, item.carried);
                    continue;
                }
                for (uint32_t c = node.first + 2; c-- > node.first;) wanted(item, c, thread, stack);
            }
            if (progress) progress();
        }
    });
}

void markVisibleObjects(const HierarchyView& h, std::span<const Object> objects, const glm::mat4& vp, ThreadPool& pool,
                        const std::function<bool(uint32_t)>& visible, std::span<uint8_t> accepted,
                        const std::function<void()>& progress)
{
    std::memset(accepted.data(), 0, accepted.size());
    if (objects.empty()) return;
    visitObjectsInView(h, vp, pool, {}, [&](uint32_t o, uint32_t, float) { accepted[o] = visible(o) ? 1 : 0; }, progress);
}

}  // namespace tessera
