// The tessera executable as a user runs it: real processes, exit codes, one-line errors.
#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <regex>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "tessera_process.h"
#include "util/image.h"

namespace tessera {
namespace {

std::filesystem::path tempFile(const std::string& name, const std::string& content)
{
    auto path = std::filesystem::temp_directory_path() / ("tessera-cli-" + std::to_string(getpid()) + "-" + name);
    std::ofstream(path) << content;
    return path;
}

TEST(Cli, InfoPrintsTheTriangleCountAsAPlainNumber)
{
    ProcessResult run = runTessera({"--log-level", "off", "info", "plant:300K"});
    ASSERT_EQ(run.exit_code, 0) << run.err;
    std::smatch m;
    ASSERT_TRUE(std::regex_search(run.out, m, std::regex(R"((\d+) triangles)"))) << run.out;
    uint64_t triangles = std::stoull(m[1]);
    EXPECT_GE(triangles, 300'000u);
    EXPECT_LE(triangles, 330'000u);
    for (const char* field : {"objects", "vertices", "bounds", "memory"}) EXPECT_NE(run.out.find(field), std::string::npos) << field;
}

TEST(Cli, InfoOfReplicatedSceneMultipliesObjects)
{
    ProcessResult one = runTessera({"--log-level", "off", "info", "plant:100K"});
    ProcessResult six = runTessera({"--log-level", "off", "info", "plant:100K", "--replicate", "2x3"});
    ASSERT_EQ(one.exit_code, 0);
    ASSERT_EQ(six.exit_code, 0);
    std::smatch a, b;
    std::regex triangles(R"((\d+) triangles)");
    ASSERT_TRUE(std::regex_search(one.out, a, triangles));
    ASSERT_TRUE(std::regex_search(six.out, b, triangles));
    EXPECT_EQ(std::stoull(b[1]), 6 * std::stoull(a[1]));
}

// launch/demo passes its own options and then the caller's: the caller's must win.
TEST(Cli, ARenderOptionGivenTwiceTakesTheLastValue)
{
    ScopedTempDir out("cli-repeated-option");
    ProcessResult run = runTessera({"--log-level", "warn", "render", "--scene", "plant:50K", "--tile", "32x32", "--frames", "1",
                                    "--frames", "2", "--save-frames", "none", "--out", out.string()});
    ASSERT_EQ(run.exit_code, 0) << run.err;
    EXPECT_NE(run.out.find("2 frames at"), std::string::npos) << run.out;
}

TEST(Cli, MalformedGltfExitsWithCode2AndOneLineNamingTheFile)
{
    auto path = tempFile("broken.gltf", R"({"asset": {"version": "2.0"}, "meshes": [ {"primitives": )");
    expectOneLineError(runTessera({"--log-level", "off", "info", path.string()}), path.string());
}

TEST(Cli, MalformedGltfIsAlsoAnErrorForRender)
{
    auto path = tempFile("wrong-types.gltf", R"({"asset": {"version": "2.0"}, "scene": "zero", "nodes": 5})");
    expectOneLineError(runTessera({"--log-level", "off", "render", "--scene", path.string(), "--out", "/tmp/x.png"}),
                       path.string());
}

TEST(Cli, MissingFileAndBadSpecsAreOneLineErrors)
{
    expectOneLineError(runTessera({"--log-level", "off", "info", "/nonexistent/model.glb"}), "/nonexistent/model.glb");
    expectOneLineError(runTessera({"--log-level", "off", "info", "plant:lots"}), "plant:lots");
    expectOneLineError(runTessera({"--log-level", "off", "info", "plant:10M", "--replicate", "0x3"}), "--replicate");
    auto text = tempFile("scene.obj", "v 0 0 0\n");
    expectOneLineError(runTessera({"--log-level", "off", "info", text.string()}), ".obj");
}

TEST(Cli, BadRenderOptionsAreOneLineErrors)
{
    auto render = [](std::vector<std::string> extra) {
        std::vector<std::string> args{"--log-level", "off", "render", "--scene", "plant:10K", "--tile", "64x48"};
        args.insert(args.end(), extra.begin(), extra.end());
        return runTessera(args);
    };
    expectOneLineError(render({"--camera", "1,2,3"}), "--camera");
    expectOneLineError(render({"--out", "/proc/no-such-dir/out"}), "--out");
    expectOneLineError(render({"--gpus", "3", "--wall", "2x2"}), "--wall");
    expectOneLineError(render({"--wall", "9x8"}), "72 workers");
    expectOneLineError(render({"--wall", "2by2"}), "--wall");
    expectOneLineError(render({"--tile", "8x8"}), "--tile");
    expectOneLineError(render({"--balance", "magic"}), "--balance");
    expectOneLineError(render({"--frames", "3", "--save-frames", "1,7"}), "--save-frames");
    expectOneLineError(render({"--save-frames", "2-1"}), "--save-frames");
    expectOneLineError(render({"--gpus", "2", "--device", "0,0,0"}), "--device");
    expectOneLineError(render({"--device", "7"}), "--device 7");
    expectOneLineError(render({"--path", "/nonexistent/path.json"}), "/nonexistent/path.json");
    expectOneLineError(render({"--stats", "/nonexistent/dir/stats.csv"}), "--stats");
    ProcessResult too_many = runTessera({"--log-level", "off", "render", "--gpus", "65"});
    EXPECT_EQ(too_many.exit_code, 2);
    ProcessResult unknown = runTessera({"render", "--no-such-option"});
    EXPECT_EQ(unknown.exit_code, 2);
}

TEST(Cli, RenderWritesTheWallAndItsTiles)
{
    ScopedTempDir out("render-out");
    ProcessResult run = runTessera({"--log-level", "warn", "render", "--scene", "plant:100K", "--gpus", "2", "--tile", "48x64",
                                    "--frames", "2", "--out", out.string(), "--validation"});
    ASSERT_EQ(run.exit_code, 0) << run.err;
    EXPECT_NE(run.out.find("frames/s"), std::string::npos) << run.out;
    EXPECT_NE(run.out.find("balance max/mean"), std::string::npos) << run.out;
    ImageRgba8 wall = readPng(out / "wall-0001.png");
    EXPECT_EQ(wall.width, 96u);
    EXPECT_EQ(wall.height, 64u);
    for (uint32_t j = 0; j < 2; ++j) {
        ImageRgba8 tile = readPng(out / ("tile-" + std::to_string(j) + "-0001.png"));
        ImageRgba8 expected = crop(wall, 48 * j, 0, 48, 64);
        EXPECT_EQ(compareImages(tile, expected).differing_pixels, 0u) << "tile " << j;
    }
    EXPECT_FALSE(std::filesystem::exists(out / "wall-0000.png")) << "by default only the last frame is saved";
}

}  // namespace
}  // namespace tessera
