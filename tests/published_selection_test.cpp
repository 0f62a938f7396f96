// The published LOD selection: what a worker reads is what the coordinator selected, in
// another process too; a slot that does not hold the frame, was replaced, or breaks an
// invariant is refused before the worker's selection changes.
#include <cstring>
#include <random>

#include <gtest/gtest.h>

#include "forked_child.h"
#include "lod/lod_prefix.h"
#include "lod/lod_selection.h"
#include "plant/plant.h"
#include "scene/camera_path.h"
#include "synthetic_lod.h"
#include "transport/transport_error.h"
#include "wall/published_selection.h"

namespace tessera {
namespace {

constexpr uint32_t kWidth = 960, kHeight = 540;
constexpr uint64_t kBudget = 200'000;

const Scene& lodPlant()
{
    static const Scene scene = [] {
        Scene s = generatePlant({1'000'000, 5});
        test::prepareSyntheticLod(s, 11);
        return s;
    }();
    return scene;
}

// A block for the plant under kBudget, in memory that forked children share.
struct Block {
    explicit Block(const SceneView& view)
        : capacity(PublishedSelection::capacityFor(view.objects.size(), kBudget)),
          memory(PublishedSelection::bytesFor(capacity))
    {
        PublishedSelection::initialize(memory.data(), memory.size(), view.objects.size(), capacity);
    }
    uint64_t capacity;
    SharedMapping memory;
};

// A coordinator's and a worker's side of one block.
struct BothSides {
    SceneView view = lodPlant().view();
    Block block{view};
    PublishedSelection coordinator{block.memory.data(), block.memory.size(), view.objects.size()};
    PublishedSelection worker{block.memory.data(), block.memory.size(), view.objects.size()};
    ThreadPool pool{2};
};

// The selection at the walkthrough's first camera.
LodSelection firstFrame(const SceneView& view, ThreadPool& pool)
{
    LodSelection selected;
    selectLod(view, sampledWalkthrough(view, float(kWidth) / float(kHeight), 1).frames[0], kWidth, kHeight, kBudget, pool, selected);
    return selected;
}

void expectSameSelection(const LodSelection& read, const LodSelection& selected)
{
    ASSERT_EQ(read.vertices, selected.vertices);
    ASSERT_EQ(read.triangles, selected.triangles);
    ASSERT_EQ(read.footprints, selected.footprints);
    ASSERT_EQ(read.scratch.written, selected.scratch.written);
    EXPECT_EQ(selectionHash(read), selectionHash(selected));
    EXPECT_EQ(read.budget, selected.budget);
    EXPECT_EQ(read.selected_triangles, selected.selected_triangles);
    EXPECT_EQ(read.visible_objects, selected.visible_objects);
    EXPECT_EQ(read.dropped_objects, selected.dropped_objects);
    EXPECT_EQ(read.drawn_proxies, selected.drawn_proxies);
    EXPECT_EQ(read.threshold_pixels, selected.threshold_pixels);
    EXPECT_EQ(read.max_error_pixels, selected.max_error_pixels);
    EXPECT_EQ(read.mean_error_pixels, selected.mean_error_pixels);
}

// The slot of `frame`'s records, for damaging them.
SelectedObject* recordsOf(Block& block, uint64_t frame)
{
    auto* base = static_cast<std::byte*>(block.memory.data());
    uint64_t slot_bytes = 0;
    std::memcpy(&slot_bytes, base + offsetof(PublishedSelectionHeader, slot_bytes), 8);
    // Header rounded to 64 bytes, then the slot: its sequence word and 12 header words.
    return reinterpret_cast<SelectedObject*>(base + 64 + (frame % 2) * slot_bytes + 8 + 12 * 8);
}

TEST(PublishedSelection, ReadsWhatWasSelectedFrameAfterFrameAlongTheWalkthrough)
{
    BothSides sides;
    const SceneView& view = sides.view;
    LodSelection selected, read;
    CameraPath path = sampledWalkthrough(view, float(kWidth) / float(kHeight), 24);
    for (uint64_t f = 0; f < path.frames.size(); ++f) {
        selectLod(view, path.frames[f], kWidth, kHeight, kBudget, sides.pool, selected);
        ASSERT_GT(selected.footprints.size(), 0u) << "frame " << f;
        sides.coordinator.publish(f, selected);
        // The worker's arrays from the frame before are reset where they held something.
        sides.worker.read(f, view, kWidth, kHeight, read);
        expectSameSelection(read, selected);
        // Not published yet, and two frames back (its slot holds this frame now): refused.
        EXPECT_THROW(sides.worker.read(f + 1, view, kWidth, kHeight, read), TransportError);
        if (f >= 2) {
            EXPECT_THROW(sides.worker.read(f - 2, view, kWidth, kHeight, read), MembershipChanged);
        }
        expectSameSelection(read, selected);
    }
}

TEST(PublishedSelection, AnotherProcessReadsTheSameSelection)
{
    BothSides sides;
    const SceneView& view = sides.view;
    LodSelection selected;
    CameraPath path = sampledWalkthrough(view, float(kWidth) / float(kHeight), 5);
    selectLod(view, path.frames[3], kWidth, kHeight, kBudget, sides.pool, selected);
    sides.coordinator.publish(7, selected);
    const uint64_t hash = selectionHash(selected);
    Child child([&] {
        PublishedSelection worker(sides.block.memory.data(), sides.block.memory.size(), view.objects.size());
        LodSelection read;
        worker.read(7, view, kWidth, kHeight, read);
        if (selectionHash(read) != hash || read.footprints != selected.footprints) return childFailure(1, "a different selection");
        return 0;
    });
    EXPECT_EQ(child.wait(), 0);
}

TEST(PublishedSelection, RefusesDamagedRecordsBeforeTheSelectionChanges)
{
    const SceneView view = lodPlant().view();
    ThreadPool pool(2);
    const LodSelection selected = firstFrame(view, pool);
    ASSERT_GT(selected.footprints.size(), 2u);
    std::mt19937 random(5);
    struct Damage {
        const char* what;
        std::function<void(SelectedObject&)> apply;
    };
    const std::vector<Damage> damages = {
        {"object beyond the scene", [&](SelectedObject& r) { r.object = uint32_t(view.objects.size()); }},
        {"object out of order", [&](SelectedObject& r) { r.object = 0; }},
        {"vNum above the mesh", [&](SelectedObject& r) { r.vertices = view.meshes[view.objects[r.object].mesh].vertex_count + 1; }},
        {"vNum 0", [&](SelectedObject& r) { r.vertices = 0; }},
        {"tNum not the step's", [&](SelectedObject& r) { r.triangles += 1; }},
        {"footprint off screen", [&](SelectedObject& r) { r.x1 = float(kWidth) + 1.0f; }},
        {"footprint NaN", [&](SelectedObject& r) { r.y0 = std::numeric_limits<float>::quiet_NaN(); }},
    };
    for (const Damage& damage : damages) {
        for (int trial = 0; trial < 20; ++trial) {
            Block block(view);
            PublishedSelection coordinator(block.memory.data(), block.memory.size(), view.objects.size());
            PublishedSelection worker(block.memory.data(), block.memory.size(), view.objects.size());
            coordinator.publish(0, selected);
            size_t i = 1 + random() % (selected.footprints.size() - 1);  // not the first: "out of order" needs one before
            SelectedObject& record = recordsOf(block, 0)[i];
            ASSERT_EQ(record.object, selected.footprints[i].object);
            damage.apply(record);
            LodSelection read;
            read.vertices.assign(view.objects.size(), 0);
            read.triangles.assign(view.objects.size(), 0);
            EXPECT_THROW(worker.read(0, view, kWidth, kHeight, read), TransportError) << damage.what;
            EXPECT_TRUE(read.footprints.empty()) << damage.what;
            EXPECT_EQ(std::count(read.vertices.begin(), read.vertices.end(), 0u), ptrdiff_t(view.objects.size())) << damage.what;
        }
    }
}

TEST(PublishedSelection, ASlotBeingRewrittenIsAChangedMembershipNotAFault)
{
    BothSides sides;
    const SceneView& view = sides.view;
    const LodSelection selected = firstFrame(view, sides.pool);
    LodSelection read;
    EXPECT_THROW(sides.worker.read(0, view, kWidth, kHeight, read), TransportError);  // nothing published yet
    sides.coordinator.publish(0, selected);
    sides.coordinator.publish(2, selected);  // the same slot, two frames on: frame 0 is gone
    EXPECT_THROW(sides.worker.read(0, view, kWidth, kHeight, read), MembershipChanged);
    // A write in progress: odd sequence.
    auto* sequence = reinterpret_cast<uint64_t*>(static_cast<std::byte*>(sides.block.memory.data()) + 64);
    *sequence |= 1;
    EXPECT_THROW(sides.worker.read(2, view, kWidth, kHeight, read), MembershipChanged);
}

TEST(PublishedSelection, AttachingChecksTheBlockAndPublishingChecksTheCapacity)
{
    const SceneView view = lodPlant().view();
    Block block(view);
    EXPECT_THROW(PublishedSelection(block.memory.data(), block.memory.size(), view.objects.size() + 1), TransportError);
    EXPECT_THROW(PublishedSelection(block.memory.data(), 16, view.objects.size()), TransportError);
    EXPECT_EQ(PublishedSelection::capacityFor(100, kFullDetail), 100u);
    EXPECT_EQ(PublishedSelection::capacityFor(100, 40), 40u);

    ThreadPool pool(2);
    const LodSelection selected = firstFrame(view, pool);
    const uint64_t small = selected.footprints.size() - 1;
    SharedMapping memory(PublishedSelection::bytesFor(small));
    PublishedSelection::initialize(memory.data(), memory.size(), view.objects.size(), small);
    PublishedSelection coordinator(memory.data(), memory.size(), view.objects.size());
    EXPECT_THROW(coordinator.publish(0, selected), std::runtime_error);
}

}  // namespace
}  // namespace tessera
