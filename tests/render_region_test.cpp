// A region render equals the same rectangle of the full-screen render, bit for bit: what
// the load balancer and the frame exchange rely on.
#include <cstdlib>
#include <cstring>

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

void expectRegionsMatchCrops(Renderer& renderer, const Camera& camera, const Canvas& canvas, uint64_t seed, int rect_count)
{
    const uint32_t width = canvas.width, height = canvas.height;
    ImageRgba8 full, region;
    renderer.render(camera, canvas, {0, 0, width, height}, nullptr, full);
    Lcg random{seed};
    for (int i = 0; i < rect_count; ++i) {
        PixelRect rect = randomRect(random, width, height);
        renderer.render(camera, canvas, rect, nullptr, region);
        ImageRgba8 expected = crop(full, rect.x, rect.y, rect.width, rect.height);
        ImageDifference diff = compareImages(region, expected);
        ASSERT_EQ(diff.differing_pixels, 0u) << "region " << rect.width << "x" << rect.height << "+" << rect.x << "+" << rect.y
                                             << " differs from the crop of the full frame in " << diff.differing_pixels << " of " << rect.area() << " pixels";
    }
}

void expectRegionsMatchCrops(Renderer& renderer, const Camera& camera, uint32_t width, uint32_t height, uint64_t seed,
                             int rect_count)
{
    expectRegionsMatchCrops(renderer, camera, canvasFor(width, height), seed, rect_count);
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

// Small canvas blocks, so that regions straddle many of them: each part must still be the
// full frame's, drawn with its block's projection and viewport.
TEST_F(RegionRender, RegionsAcrossManyCanvasBlocksMatch)
{
    Camera camera = defaultCamera(scene_->bounds(), 333.0f / 197.0f);
    Canvas canvas = canvasFor(333, 197, 40);
    ASSERT_GE(canvas.columns * canvas.rows, 30u);
    expectRegionsMatchCrops(*renderer_, camera, canvas, 4, 40);
}

// A screen wider than any device's largest image or viewport, under a device memory budget
// that whole-screen targets (20000 x 1200 x 8 bytes = 183 MiB) would break: only blocks exist
// on the device.
TEST_F(RegionRender, AScreenWiderThanTheDeviceLimitsRendersWithinABudgetBelowOneScreen)
{
    Renderer small(RendererOptions{0, false, 48ull << 20});
    small.setScene(scene_->view());
    Camera camera = defaultCamera(scene_->bounds(), 20000.0f / 1200.0f);
    Canvas canvas = canvasFor(20000, 1200);
    ASSERT_GT(canvas.width, 16384u);
    ImageRgba8 full, part;
    small.render(camera, canvas, canvas.screen(), nullptr, full);
    EXPECT_LE(small.allocatedBytes(), 48ull << 20);
    PixelRect rect{9000, 300, 3000, 700};  // across block edges
    small.render(camera, canvas, rect, nullptr, part);
    EXPECT_EQ(compareImages(part, crop(full, rect.x, rect.y, rect.width, rect.height)).differing_pixels, 0u);
    ImageRgba8 background(rect.width, rect.height);
    for (size_t p = 0; p < background.pixels.size(); p += 4) std::copy_n(part.pixels.data(), 4, background.pixels.data() + p);
    EXPECT_GT(compareImages(part, background).differing_pixels, 1000u) << "nothing drawn";
    EXPECT_EQ(small.validationMessages(), 0u);
}

TEST(Canvas, BlocksTileTheScreenAndStayWithinTheLimit)
{
    for (uint32_t w : {1u, 7u, 1023u, 1024u, 1025u, 1920u, 19200u, 23040u})
        for (uint32_t h : {1u, 540u, 2160u, 8640u}) {
            Canvas c = canvasFor(w, h);
            EXPECT_LE(c.block_width, kCanvasBlockLimit);
            EXPECT_LE(c.block_height, kCanvasBlockLimit);
            EXPECT_GE(uint64_t(c.block_width) * c.columns, w);
            EXPECT_LT(uint64_t(c.block_width) * (c.columns - 1), w) << "no block lies wholly off the screen";
            uint64_t area = 0;
            for (const CanvasBlock& b : blocksOf(c, c.screen())) area += b.part.area();
            EXPECT_EQ(area, uint64_t(w) * h);
        }
    EXPECT_EQ(canvasFor(1920, 1080).block_width, 960u);
    EXPECT_EQ(canvasFor(1920, 1080).block_height, 540u);
    EXPECT_EQ(canvasFor(19200, 2160).block_width, 1011u);  // 19 blocks
}

TEST(Canvas, AOneBlockScreenKeepsItsProjectionBitForBit)
{
    glm::mat4 vp = viewProjection(Camera{}, 1.5f);
    glm::mat4 same = blockProjection(vp, canvasFor(960, 640), 0, 0);
    EXPECT_EQ(std::memcmp(&vp, &same, sizeof vp), 0);
    // A block's projection maps the block's corners onto the NDC square's.
    Canvas c = canvasFor(3000, 1000);
    glm::mat4 b = blockProjection(vp, c, 1, 0);
    glm::vec4 p = vp * glm::vec4(0.3f, -0.2f, -3.0f, 1.0f), q = b * glm::vec4(0.3f, -0.2f, -3.0f, 1.0f);
    float screen_x = (p.x / p.w * 0.5f + 0.5f) * 3000.0f, block_x = (q.x / q.w * 0.5f + 0.5f) * float(c.block_width);
    EXPECT_NEAR(screen_x - float(c.block_width), block_x, 1e-2f);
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
    EXPECT_THROW(renderer_->render(camera, 64, 64, {60, 0, 8, 8}), std::invalid_argument);
    EXPECT_THROW(renderer_->render(camera, 64, 64, {0, 0, 0, 8}), std::invalid_argument);
}

}  // namespace
}  // namespace tessera
