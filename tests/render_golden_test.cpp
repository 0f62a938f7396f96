// Renders small scenes and compares them with reference images in tests/data, made on
// lavapipe. On lavapipe the render must equal its reference bit for bit; a real GPU
// rasterises slightly differently, so there the comparison has a tolerance.
// TESSERA_UPDATE_GOLDEN=1 rewrites the references (review them before committing).
#include <cstdlib>
#include <filesystem>

#include <gtest/gtest.h>

#include "plant/plant.h"
#include "renderer.h"
#include "test_scenes.h"

namespace tessera {
namespace {

void expectMatchesGolden(const Scene& scene, const Camera& camera, uint32_t width, uint32_t height, const std::string& name)
{
    Renderer renderer(RendererOptions{});
    renderer.setScene(scene.view());
    ImageRgba8 image = renderer.render(camera, width, height, {0, 0, width, height});
    EXPECT_EQ(renderer.validationMessages(), 0u);

    std::filesystem::path golden = std::filesystem::path(TESSERA_TEST_DATA) / name;
    if (const char* update = std::getenv("TESSERA_UPDATE_GOLDEN"); update && std::string(update) == "1") {
        writePng(golden, image);
        GTEST_SKIP() << "rewrote " << golden;
    }
    ImageRgba8 reference = readPng(golden);
    ASSERT_EQ(reference.width, width);
    ASSERT_EQ(reference.height, height);
    if (renderer.deviceName().find("llvmpipe") != std::string::npos) {
        EXPECT_TRUE(image.pixels == reference.pixels)
            << name << ": lavapipe renders its own reference bit for bit; " << compareImages(image, reference, 0).differing_pixels
            << " pixels differ";
    } else {
        ImageDifference diff = compareImages(image, reference, 24);
        EXPECT_LT(diff.mean_abs_delta, 1.0) << name;
        EXPECT_LT(double(diff.differing_pixels), 0.01 * width * height) << name;
    }
    if (::testing::Test::HasFailure()) {
        auto failed = std::filesystem::temp_directory_path() / ("failed-" + name);
        writePng(failed, image);
        ADD_FAILURE() << "the render was written to " << failed;
    }
}

TEST(GoldenImage, SmallPlant)
{
    Scene scene = generatePlant(PlantParams{600'000, 1});
    Camera camera = defaultCamera(scene.bounds(), 320.0f / 200.0f);
    expectMatchesGolden(scene, camera, 320, 200, "golden-plant-600k.png");
}

TEST(GoldenImage, RandomObjectsWithMirroredAndScaledInstances)
{
    Scene scene = test::randomScene(300, 5);
    Camera camera = defaultCamera(scene.bounds(), 256.0f / 160.0f);
    expectMatchesGolden(scene, camera, 256, 160, "golden-random-objects.png");
}

TEST(GoldenImage, DetectsAChangedImage)
{
    // The comparison itself must fail on a visibly different picture.
    Scene scene = test::randomScene(300, 5);
    Camera camera = defaultCamera(scene.bounds(), 256.0f / 160.0f);
    camera.eye += glm::vec3(2.0f, 0.0f, 0.0f);
    Renderer renderer(RendererOptions{});
    renderer.setScene(scene.view());
    ImageRgba8 moved = renderer.render(camera, 256, 160, {0, 0, 256, 160});
    ImageRgba8 reference = readPng(std::filesystem::path(TESSERA_TEST_DATA) / "golden-random-objects.png");
    EXPECT_GT(compareImages(moved, reference, 24).differing_pixels, 256u * 160u / 100);
}

}  // namespace
}  // namespace tessera
