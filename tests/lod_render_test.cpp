// The device side of LOD and out-of-core rendering: the reformation shader's triangles are the
// CPU reference's, streaming under a tight memory budget changes no pixel, the resident set
// equals the frame's need after every frame, and the budget is never exceeded.
#include <cstdlib>

#include <gtest/gtest.h>

#include "device_geometry.h"
#include "lod/lod_prefix.h"
#include "lod/lod_selection.h"
#include "plant/plant.h"
#include "renderer.h"
#include "scene/camera_path.h"
#include "synthetic_lod.h"
#include "test_scenes.h"
#include "util/error.h"

namespace tessera {
namespace {

constexpr uint32_t kWidth = 480, kHeight = 270;

// The objects `lod` draws, each with its LOD spelled out as a plain mesh of its own.
Scene spelledOut(const SceneView& view, const LodSelection& lod)
{
    Scene out;
    for (size_t o = 0; o < view.objects.size(); ++o) {
        if (lod.vertices[o] == 0) continue;
        const Object& object = view.objects[o];
        const Mesh& mesh = view.meshes[object.mesh];
        std::vector<uint32_t> indices = lodIndices(view, mesh, lod.vertices[o]);
        uint32_t m = out.addMesh(view.vertices.subspan(mesh.first_vertex, mesh.vertex_count), indices);
        out.addObject(m, object.transform, object.color);
    }
    return out;
}

void expectNoValidationMessages(const Renderer& renderer)
{
    if (std::getenv("TESSERA_VALIDATION")) {
        EXPECT_TRUE(renderer.validationEnabled());
    }
    EXPECT_EQ(renderer.validationMessages(), 0u);
}

TEST(LodRender, ReformedTrianglesAreTheCpuReferencesBitForBit)
{
    Scene scene = test::randomScene(150, 13);
    test::prepareSyntheticLod(scene, 5, 0.2f);
    SceneView view = scene.view();
    ThreadPool pool(1);
    Renderer renderer(RendererOptions{});
    renderer.setScene(view);
    Renderer reference_renderer(RendererOptions{});
    Camera camera = defaultCamera(view.bounds, float(kWidth) / kHeight);
    LodSelection lod;
    for (uint64_t budget : {uint64_t(2'000), uint64_t(20'000), kFullDetail}) {
        selectLod(view, camera, kWidth, kHeight, budget, pool, lod);
        ASSERT_GT(lod.selected_triangles, 0u);
        ImageRgba8 image = renderer.render(camera, kWidth, kHeight, {0, 0, kWidth, kHeight}, &lod);
        EXPECT_EQ(renderer.lastStats().triangles_drawn, lod.selected_triangles);

        Scene reference = spelledOut(view, lod);
        reference_renderer.setScene(reference.view());
        ImageRgba8 expected = reference_renderer.render(camera, kWidth, kHeight, {0, 0, kWidth, kHeight});
        ImageDifference diff = compareImages(image, expected);
        EXPECT_EQ(diff.differing_pixels, 0u) << "budget " << budget;
    }
    expectNoValidationMessages(renderer);
    expectNoValidationMessages(reference_renderer);
}

// What the scene's geometry occupies in the pool at full detail.
uint64_t fullGeometryBytes(const SceneView& view)
{
    uint64_t pages = 0;
    for (const Mesh& m : view.meshes) pages += pagesFor({m.vertex_count, m.vertex_count, m.triangleCount()});
    return pages * kPageBytes;
}

TEST(LodRender, StreamingUnderABudgetBelowTheSceneChangesNoPixelAndKeepsTheResidentSetExact)
{
    Scene scene = generatePlant({1'500'000, 4});
    test::prepareSyntheticLod(scene, 9);
    SceneView view = scene.view();
    const uint64_t targets = uint64_t(kWidth) * kHeight * 12 + (4u << 20);
    const uint64_t budget = targets + fullGeometryBytes(view) / 3;
    ASSERT_LT(budget - targets, view.vertices.size_bytes() + view.indices.size_bytes()) << "the budget must be below the scene";

    Renderer tight(RendererOptions{0, false, budget});
    Renderer roomy(RendererOptions{});
    tight.setScene(view);
    roomy.setScene(view);
    ThreadPool pool(2);
    CameraPath path = walkthroughPath(view, float(kWidth) / kHeight, 40);
    LodSelection lod;
    FrameDemand demand;
    uint64_t uploaded = 0, reuploaded = 0, rendered = 0;
    for (uint64_t f = 0; f < path.frames.size(); ++f) {
        const Camera& camera = path.at(f);
        selectLod(view, camera, kWidth, kHeight, 120'000, pool, lod);
        uint32_t shift = uint32_t(f % 3) * 40, trim = uint32_t(f % 2) * 60;
        PixelRect region{shift, 0, kWidth - shift, kHeight - trim};
        if (!tight.fits(lod, kWidth, kHeight, region)) continue;
        ImageRgba8 a = tight.render(camera, kWidth, kHeight, region, &lod);
        ImageRgba8 b = roomy.render(camera, kWidth, kHeight, region, &lod);
        ASSERT_EQ(compareImages(a, b).differing_pixels, 0u) << "frame " << f;
        ASSERT_LE(tight.allocatedBytes(), budget) << "frame " << f;
        planFrame(view, lod, canvasFor(kWidth, kHeight), region, demand);
        ASSERT_TRUE(std::equal(demand.needs.begin(), demand.needs.end(), tight.residentSet().begin(), tight.residentSet().end()))
            << "frame " << f << ": the resident set is not the selection";
        uploaded += tight.lastStats().uploaded_bytes;
        for (const MeshPrefix& p : demand.needs) reuploaded += uint64_t(p.vertices) * 24 + p.collapse * 4 + p.triangles * 12;
        ++rendered;
    }
    EXPECT_GT(rendered, path.frames.size() / 2) << "the budget should hold most frames";
    // Frame coherence: a smooth path streams a fraction of what re-uploading every frame would.
    EXPECT_LT(uploaded, reuploaded / 2);
    expectNoValidationMessages(tight);
}

TEST(LodRender, AFrameThatDoesNotFitTheBudgetIsRefusedWithAClearError)
{
    Scene scene = test::randomScene(300, 3);
    SceneView view = scene.view();
    const uint64_t budget = uint64_t(kWidth) * kHeight * 12 + (2u << 20);
    Renderer renderer(RendererOptions{0, false, budget});
    renderer.setScene(view);
    ThreadPool pool(1);
    LodSelection lod;
    Camera camera = defaultCamera(view.bounds, float(kWidth) / kHeight);
    selectLod(view, camera, kWidth, kHeight, kFullDetail, pool, lod);
    // Multiply the scene's need past the pool by drawing it at full detail many times over.
    Scene heavy = test::randomScene(300, 3);
    for (int i = 0; i < 6; ++i) {
        Scene more = test::randomScene(300, 3);
        for (const Object& o : more.objects) heavy.addObject(o.mesh, o.transform, o.color);
    }
    renderer.setScene(heavy.view());
    selectLod(heavy.view(), camera, kWidth, kHeight, kFullDetail, pool, lod);
    // The premise, fixed by the scene and the budget: seven copies at full detail outgrow the pool.
    ASSERT_FALSE(renderer.fits(lod, kWidth, kHeight, {0, 0, kWidth, kHeight}));
    EXPECT_THROW(renderer.render(camera, kWidth, kHeight, {0, 0, kWidth, kHeight}, &lod), InputError);
    EXPECT_LE(renderer.allocatedBytes(), budget);
}

TEST(LodRender, ABudgetTooSmallForTheRenderTargetsIsAnInputError)
{
    Scene scene = test::randomScene(20, 3);
    Renderer renderer(RendererOptions{0, false, 1u << 20});
    renderer.setScene(scene.view());
    Camera camera = defaultCamera(scene.view().bounds, float(kWidth) / kHeight);
    EXPECT_THROW(renderer.render(camera, kWidth, kHeight, {0, 0, kWidth, kHeight}), InputError);
}

}  // namespace
}  // namespace tessera
