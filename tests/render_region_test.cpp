// A region render equals the same rectangle of the full-screen render, bit for bit: what
// the load balancer and the frame exchange rely on.
#include <cstdlib>

#include <gtest/gtest.h>

#include "renderer.h"
#include "util/error.h"
#include "test_scenes.h"

namespace tessera {
namespace {

struct Lcg {
    uint64_t state;
    uint32_t below(uint32_t n)
    {
        state = state * 6364136223846793005ull + 1442695040888963407ull;
        return uint32_t((state >> 33) % n);
    }
};

PixelRect randomRect(Lcg& random, uint32_t width, uint32_t height)
{
    switch (random.below(4)) {
    case 0: return {random.below(width), random.below(height), 1, 1};  // single pixels
    case 1: {  // full-height strip, as the balancer's column splits make
        uint32_t x = random.below(width);
        return {x, 0, 1 + random.below(width - x), height};
    }
    default: {
        uint32_t x = random.below(width), y = random.below(height);
        return {x, y, 1 + random.below(width - x), 1 + random.below(height - y)};
    }
    }
}

class RegionRender : public ::testing::Test {
protected:
    static void SetUpTestSuite()
    {
        scene_ = new Scene(test::randomScene(400, 7));
        renderer_ = new Renderer(RendererOptions{});
        renderer_->setScene(scene_->view());
    }
    static void TearDownTestSuite()
    {
        delete renderer_;
        delete scene_;
    }
    void TearDown() override
    {
        // ctest runs the suite with TESSERA_VALIDATION=1 (tests/CMakeLists.txt).
        if (std::getenv("TESSERA_VALIDATION")) {
            EXPECT_TRUE(renderer_->validationEnabled());
        }
        EXPECT_EQ(renderer_->validationMessages(), 0u);
    }
    static Scene* scene_;
    static Renderer* renderer_;
};
Scene* RegionRender::scene_ = nullptr;
Renderer* RegionRender::renderer_ = nullptr;

void expectRegionsMatchCrops(Renderer& renderer, const Camera& camera, uint32_t width, uint32_t height, uint64_t seed,
                             int rect_count)
{
    ImageRgba8 full = renderer.render(camera, width, height, {0, 0, width, height});
    Lcg random{seed};
    for (int i = 0; i < rect_count; ++i) {
        PixelRect rect = randomRect(random, width, height);
        ImageRgba8 region = renderer.render(camera, width, height, rect);
        ImageRgba8 expected = crop(full, rect.x, rect.y, rect.width, rect.height);
        ImageDifference diff = compareImages(region, expected);
        ASSERT_EQ(diff.differing_pixels, 0u) << "region " << rect.width << "x" << rect.height << "+" << rect.x << "+" << rect.y
                                             << " differs from the crop of the full frame in " << diff.differing_pixels << " of " << rect.area() << " pixels";
    }
}

TEST_F(RegionRender, RandomRectanglesMatchFullFrameFromOutside)
{
    Camera camera = defaultCamera(scene_->bounds(), 333.0f / 197.0f);
    expectRegionsMatchCrops(*renderer_, camera, 333, 197, 1, 40);
}

TEST_F(RegionRender, RandomRectanglesMatchFullFrameFromInsideTheScene)
{
    // Objects behind the camera and straddling the near plane.
    Camera camera;
    camera.eye = {0.5f, 0.2f, 0.3f};
    camera.target = {4.0f, -0.5f, -3.0f};
    camera.fov_y_degrees = 75.0f;
    camera.near_plane = 0.01f;
    expectRegionsMatchCrops(*renderer_, camera, 256, 256, 2, 40);
}

TEST_F(RegionRender, WideScreenStripsMatch)
{
    Camera camera = defaultCamera(scene_->bounds(), 4.0f);
    expectRegionsMatchCrops(*renderer_, camera, 800, 200, 3, 20);
}

TEST_F(RegionRender, FullFrameIsNotBackgroundOnly)
{
    // Guards the tests above against comparing two empty images.
    Camera camera = defaultCamera(scene_->bounds(), 1.0f);
    ImageRgba8 full = renderer_->render(camera, 128, 128, {0, 0, 128, 128});
    ImageRgba8 background(128, 128);
    for (size_t p = 0; p < full.pixels.size(); p += 4) std::copy_n(full.pixels.data(), 4, background.pixels.data() + p);
    EXPECT_GT(compareImages(full, background).differing_pixels, 128u * 128u / 10);
    EXPECT_GT(renderer_->lastStats().triangles_drawn, 0u);
}

TEST_F(RegionRender, CullingDropsObjectsOutsideTheRegion)
{
    Camera camera = defaultCamera(scene_->bounds(), 1.0f);
    renderer_->render(camera, 256, 256, {0, 0, 256, 256});
    uint64_t full_objects = renderer_->lastStats().objects_drawn;
    renderer_->render(camera, 256, 256, {0, 0, 16, 16});
    EXPECT_LT(renderer_->lastStats().objects_drawn, full_objects);
}

TEST_F(RegionRender, RegionOutsideTheScreenIsAnInputError)
{
    Camera camera = defaultCamera(scene_->bounds(), 1.0f);
    EXPECT_THROW(renderer_->render(camera, 64, 64, {60, 0, 8, 8}), InputError);
    EXPECT_THROW(renderer_->render(camera, 64, 64, {0, 0, 0, 8}), InputError);
}

}  // namespace
}  // namespace tessera
