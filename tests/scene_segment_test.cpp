// The scene block every worker maps: a round trip, and a damaged block refused before anything
// trusts it (an index past its mesh, a collapse that does not go down, a range past the block).
#include <cstring>
#include <vector>

#include <gtest/gtest.h>

#include "source/cached_scene.h"
#include "source/scene_source.h"
#include "wall/scene_segment.h"

namespace tessera {
namespace {

struct Block {
    std::vector<std::byte> bytes;
    explicit Block(const SceneView& view) : bytes(sceneSegmentBytes(view, "test") + 64)
    {
        writeSceneSegment(aligned(), sceneSegmentBytes(view, "test"), view, "test");
    }
    // 64-byte aligned start inside the vector.
    std::byte* aligned() { return bytes.data() + (64 - reinterpret_cast<uintptr_t>(bytes.data()) % 64) % 64; }
    size_t size() const { return bytes.size() - 64; }
};

Scene preparedPlant()
{
    Scene scene = loadScene("plant:10K");
    preprocessScene(scene, 1);
    return scene;
}

TEST(SceneSegment, RoundTripsTheScene)
{
    Scene scene = preparedPlant();
    Block block(scene.view());
    MappedScene mapped = readSceneSegment(block.aligned(), block.size());
    EXPECT_EQ(mapped.name, "test");
    ASSERT_EQ(mapped.view.indices.size(), scene.indices.size());
    EXPECT_EQ(std::memcmp(mapped.view.indices.data(), scene.indices.data(), scene.indices.size() * 4), 0);
    EXPECT_EQ(mapped.view.collapse_to.size(), scene.collapse_to.size());
}

TEST(SceneSegment, ADamagedBlockIsRefused)
{
    Scene scene = preparedPlant();
    const SceneView view = scene.view();
    // The arrays inside the block, as the reader finds them.
    auto arraysOf = [](Block& block) { return readSceneSegment(block.aligned(), block.size()); };
    {
        Block block(view);
        MappedScene mapped = arraysOf(block);
        // An index past its mesh's vertices: the reformation would read another mesh's pages.
        auto* indices = const_cast<uint32_t*>(mapped.view.indices.data());
        indices[5] = view.meshes[0].vertex_count + 7;
        EXPECT_THROW(readSceneSegment(block.aligned(), block.size()), std::runtime_error);
    }
    {
        Block block(view);
        MappedScene mapped = arraysOf(block);
        // A collapse that does not go down: the shader's walk would never end.
        const Mesh& mesh = view.meshes[0];
        auto* collapse = const_cast<uint32_t*>(mapped.view.collapse_to.data());
        collapse[mesh.first_vertex + mesh.vertex_count - 1] = mesh.vertex_count;
        EXPECT_THROW(readSceneSegment(block.aligned(), block.size()), std::runtime_error);
    }
    {
        Block block(view);
        // Truncated: the arrays no longer fit.
        EXPECT_THROW(readSceneSegment(block.aligned(), block.size() / 2), std::runtime_error);
        EXPECT_THROW(readSceneSegment(block.aligned(), 16), std::runtime_error);
    }
}

}  // namespace
}  // namespace tessera
