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

// Runs tessera with `base` followed by each call's own arguments.
auto commandWith(std::vector<std::string> base)
{
    return [base](const std::vector<std::string>& extra) {
        std::vector<std::string> args = base;
        args.insert(args.end(), extra.begin(), extra.end());
        return runTessera(args);
    };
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
    // One block's hierarchy, shared by the six copies.
    std::smatch ha, hb;
    std::regex hierarchy(R"(hierarchy   (\d+) nodes over (\d+) objects, (\d+) cop)");
    ASSERT_TRUE(std::regex_search(one.out, ha, hierarchy)) << one.out;
    ASSERT_TRUE(std::regex_search(six.out, hb, hierarchy)) << six.out;
    EXPECT_EQ(ha[1], hb[1]);
    EXPECT_EQ(ha[2], hb[2]);
    EXPECT_EQ(std::stoull(ha[3]), 1u);
    EXPECT_EQ(std::stoull(hb[3]), 6u);
    // And one block's far-field proxies, copied with it.
    std::smatch pa, pb;
    std::regex proxies(R"(far field   (\d+) proxies \((\d+) a copy\))");
    ASSERT_TRUE(std::regex_search(one.out, pa, proxies)) << one.out;
    ASSERT_TRUE(std::regex_search(six.out, pb, proxies)) << six.out;
    EXPECT_GT(std::stoull(pa[1]), 0u);
    EXPECT_EQ(std::stoull(pb[1]), 6 * std::stoull(pa[1]));
    EXPECT_EQ(pa[2], pb[2]);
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
    auto render = commandWith({"--log-level", "off", "render", "--scene", "plant:10K", "--tile", "64x48"});
    expectOneLineError(render({"--camera", "1,2,3"}), "--camera");
    expectOneLineError(render({"--out", "/proc/no-such-dir/out"}), "--out");
    expectOneLineError(render({"--workers", "3", "--wall", "2x2"}), "--wall");
    expectOneLineError(render({"--wall", "9x8"}), "72 workers");
    expectOneLineError(render({"--wall", "2by2"}), "--wall");
    expectOneLineError(render({"--tile", "8x8"}), "--tile");
    expectOneLineError(render({"--balance", "magic"}), "--balance");
    expectOneLineError(render({"--frames", "3", "--save-frames", "1,7"}), "--save-frames");
    expectOneLineError(render({"--save-frames", "2-1"}), "--save-frames");
    expectOneLineError(render({"--workers", "2", "--device", "0,0,0"}), "--device");
    expectOneLineError(render({"--device", "7"}), "--device 7");
    expectOneLineError(render({"--path", "/nonexistent/path.json"}), "/nonexistent/path.json");
    expectOneLineError(render({"--stats", "/nonexistent/dir/stats.csv"}), "--stats");
    ProcessResult too_many = runTessera({"--log-level", "off", "render", "--workers", "65"});
    EXPECT_EQ(too_many.exit_code, 2);
    ProcessResult unknown = runTessera({"render", "--no-such-option"});
    EXPECT_EQ(unknown.exit_code, 2);
}

TEST(Cli, BadCrowdOptionsAreOneLineErrors)
{
    auto render = commandWith({"--log-level", "off", "render", "--scene", "ground:50", "--tile", "64x48"});
    expectOneLineError(render({"--crowd", "10", "--characters", "centaur"}), "centaur");
    expectOneLineError(render({"--crowd", "10", "--characters", "biped,,spider"}), "--characters");
    expectOneLineError(render({"--characters", "biped"}), "--crowd");
    expectOneLineError(render({"--crowd", "2000000"}), "--crowd");
    expectOneLineError(render({"--crowd", "-3"}), "--crowd");
    expectOneLineError(render({"--crowd", "10", "--characters", "/nonexistent/hero.glb"}), "/nonexistent/hero.glb");
    auto broken = tempFile("broken-hero.gltf", R"({"asset": {"version": "2.0"}, "nodes": [{"mesh": 0, "skin": 0}]})");
    expectOneLineError(render({"--crowd", "10", "--characters", broken.string()}), broken.string());
    expectOneLineError(runTessera({"--log-level", "off", "info", "ground:5"}), "ground:5");
    expectOneLineError(runTessera({"--log-level", "off", "info", "ground:wide"}), "ground:wide");
}

TEST(Cli, RenderWritesTheWallAndItsTiles)
{
    ScopedTempDir out("render-out");
    ProcessResult run = runTessera({"--log-level", "warn", "render", "--scene", "plant:100K", "--workers", "2", "--tile", "48x64",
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


// The cases the live-wall issue found, and the options it added: one line, exit code 2,
// before any process starts.
TEST(Cli, BadRunOptionsOfEveryCommandAreOneLineErrors)
{
    auto render = commandWith({"--log-level", "off", "render", "--scene", "plant:10K", "--tile", "64x48"});
    expectOneLineError(runTessera({"--log-level", "off", "bench", "wall", "--scene", "plant:10K", "--frames", "0"}), "--frames");
    expectOneLineError(runTessera({"--log-level", "off", "bench", "wall", "--scene", "plant:10K", "--screen", "20x20"}), "--screen");
    expectOneLineError(runTessera({"--log-level", "off", "bench", "lod", "--scene", "plant:10K", "--frames", "0"}), "--frames");
    expectOneLineError(runTessera({"--log-level", "off", "bench", "lod", "--scene", "plant:10K", "--screen", "8x8"}), "--screen");
    expectOneLineError(runTessera({"--log-level", "off", "bench", "scale", "--runs", "plant:10K@0x2"}), "--runs");
    expectOneLineError(runTessera({"--log-level", "off", "bench", "scale", "--runs", "plant:10K,nowhere.glb@2x2"}), "nowhere.glb");
    expectOneLineError(runTessera({"--log-level", "off", "bench", "scale", "--runs", "plant:10K", "--frames", "0"}), "--frames");
    expectOneLineError(runTessera({"--log-level", "off", "bench", "scale", "--runs", "plant:10K", "--budget", "0"}), "--budget");
    expectOneLineError(runTessera({"--log-level", "off", "bench", "scale", "--runs", "plant:10K", "--tile", "8x8"}), "--tile");
    auto exchange = commandWith({"--log-level", "off", "bench", "exchange"});
    expectOneLineError(exchange({"--transport", "udp"}), "--transport");
    expectOneLineError(exchange({"--share", "1.5"}), "--share");
    expectOneLineError(exchange({"--frames", "0"}), "--frames");
    expectOneLineError(exchange({"--wall", "1x1"}), "--wall");
    expectOneLineError(exchange({"--transport", "mpi"}), "mpirun -np 5");  // not started by mpirun
    expectOneLineError(render({"--sync-timeout", "0.0001"}), "--sync-timeout");
    expectOneLineError(render({"--hang-timeout", "0"}), "--hang-timeout");
    expectOneLineError(render({"--hang-timeout", "500"}), "--hang-timeout");
    expectOneLineError(render({"--restarts", "-1"}), "--restarts");
    expectOneLineError(render({"--restarts", "5000"}), "--restarts");
    expectOneLineError(render({"--display", "hologram"}), "--display");
    expectOneLineError(render({"--linger", "-1"}), "--linger");
    expectOneLineError(render({"--frames", "0"}), "--frames");
    expectOneLineError(render({"--out", "/tmp/" + std::string(300, 'a')}), "--out");
    expectOneLineError(runTessera({"--log-level", "off", "render", "--scene", "plant:10K", "--wall", "1x2", "--tile", "70000x100"}),
                       "--tile");
}

// bench quality on a small plant: the whole budget draws the reference itself (99 dB, the
// cap for identical images), a fifth of it does not, both with and without supersampling.
TEST(Cli, BenchQualityComparesBudgetsWithFullDetail)
{
    for (const char* samples : {"1", "2"}) {
        SCOPED_TRACE(samples);
        ProcessResult run = runTessera({"--log-level", "off", "bench", "quality", "--scene", "plant:40K", "--no-cache", "--budgets",
                                        "100%,20%", "--screen", "64x48", "--frames", "2", "--supersample", samples});
        ASSERT_EQ(run.exit_code, 0) << run.err;
        std::smatch m;
        ASSERT_TRUE(std::regex_search(run.out, m, std::regex(R"(\| 0\.04M \| [0-9.]+ \| ([0-9.]+) \| ([0-9.]+) \()"))) << run.out;
        EXPECT_EQ(m[1].str(), "99.00");
        EXPECT_EQ(m[2].str(), "99.00");
        ASSERT_TRUE(std::regex_search(run.out, m, std::regex(R"(\| 0\.01M \| [0-9.]+ \| ([0-9.]+) \|)"))) << run.out;
        EXPECT_LT(std::stod(m[1].str()), 99.0);
        EXPECT_EQ(run.out.find("2x2 samples a pixel") != std::string::npos, std::string(samples) == "2") << run.out;
    }
    // Full detail a quarter of a sample off is not the reference, and draws what it draws.
    ProcessResult shifted = runTessera({"--log-level", "off", "bench", "quality", "--scene", "plant:40K", "--no-cache", "--budgets",
                                        "100%", "--screen", "64x48", "--frames", "2", "--shifted-reference"});
    ASSERT_EQ(shifted.exit_code, 0) << shifted.err;
    std::smatch m;
    ASSERT_TRUE(std::regex_search(shifted.out, m, std::regex(R"(\| 0\.04M \| ([0-9.]+) \| ([0-9.]+) \|)"))) << shifted.out;
    EXPECT_EQ(m[2].str(), "99.00");
    const std::string drawn = m[1].str();
    ASSERT_TRUE(std::regex_search(shifted.out, m, std::regex(R"(\| full detail, 1/4 sample off \| ([0-9.]+) \| ([0-9.]+) \|)")))
        << shifted.out;
    EXPECT_EQ(m[1].str(), drawn);
    EXPECT_LT(std::stod(m[2].str()), 99.0);
    auto quality = commandWith({"--log-level", "off", "bench", "quality", "--scene", "plant:10K"});
    expectOneLineError(quality({"--supersample", "0"}), "--supersample");
    expectOneLineError(quality({"--supersample", "5"}), "--supersample");
    expectOneLineError(quality({"--screen", "8000x100", "--supersample", "3"}), "--supersample");
    expectOneLineError(quality({"--screen", "3000x100", "--supersample", "3", "--shifted-reference"}), "--shifted-reference");
    expectOneLineError(quality({"--screen", "8x8"}), "--screen");
    expectOneLineError(quality({"--frames", "0"}), "--frames");
    expectOneLineError(quality({"--budgets", "0%"}), "--budgets");
}

// bench exchange through shared memory: 2 of 4 workers send a quarter of a 64x48 tile each.
TEST(Cli, BenchExchangeSendsTheRegionsPieces)
{
    ProcessResult run = runTessera({"--log-level", "off", "bench", "exchange", "--wall", "2x2", "--tile", "64x48", "--frames", "5"});
    ASSERT_EQ(run.exit_code, 0) << run.err;
    EXPECT_NE(run.out.find("exchange transport=shm wall=2x2 tile=64x48 share=0.25 frames=5 mb_per_frame=0.01 mb_between_machines_per_frame=0.00 "), std::string::npos) << run.out;
}

// What once ended with an exception text: a deep --out path of a thousand characters works.
TEST(Cli, AnOutPathOfAThousandCharactersWorks)
{
    ScopedTempDir base("cli-long-out");
    std::string deep = base.string();
    while (deep.size() < 1024) deep += "/directory-of-a-long-path";
    ProcessResult run = runTessera({"--log-level", "warn", "render", "--scene", "plant:10K", "--tile", "32x32", "--out", deep});
    ASSERT_EQ(run.exit_code, 0) << run.err;
    EXPECT_TRUE(std::filesystem::exists(std::filesystem::path(deep) / "wall-0000.png"));
}

TEST(Cli, BrokenWallFilesAreOneLineErrorsNamingTheFile)
{
    const std::filesystem::path walls = std::filesystem::path(TESSERA_TEST_DATA) / "walls";
    const std::pair<const char*, const char*> cases[] = {
        {"overlapping-windows.json", "overlap"},   {"three-tiles-for-four.json", "3 entries for a 2x2 wall"},
        {"negative-bezel.json", "negative"},        {"bad-display-name.json", "not an X display name"},
        {"unknown-field.json", "unknown field"},    {"truncated.json", "not valid JSON"}};
    for (const auto& [file, problem] : cases) {
        SCOPED_TRACE(file);
        ProcessResult run = runTessera({"--log-level", "off", "render", "--scene", "plant:10K", "--wall", (walls / file).string()});
        expectOneLineError(run, problem);
        EXPECT_NE(run.err.find(file), std::string::npos) << run.err;
    }
    // A display nobody can reach, in window mode.
    expectOneLineError(runTessera({"--log-level", "off", "render", "--scene", "plant:10K", "--display", "x11", "--wall",
                                   (walls / "unreachable-display.json").string()}),
                       "cannot open X display ':97'");
    expectOneLineError(runTessera({"--log-level", "off", "render", "--scene", "plant:10K", "--wall", (walls / "truncated.json").string(),
                                   "--tile", "64x64"}),
                       "--tile");
}

TEST(Cli, AnExampleWallFileRuns)
{
    ScopedTempDir out("cli-wall-file");
    const std::string file = std::string(TESSERA_SOURCE_DIR) + "/launch/walls/2x3-bezels.json";
    ProcessResult run = runTessera({"--log-level", "warn", "render", "--scene", "plant:10K", "--wall", file, "--out", out.string()});
    ASSERT_EQ(run.exit_code, 0) << run.err;
    ImageRgba8 wall = readPng(out / "wall-0000.png");
    EXPECT_EQ(wall.width, 3u * 640 + 2 * 24);
    EXPECT_EQ(wall.height, 2u * 360 + 16);
    // The bezels are black on the wall image; the tiles are not.
    EXPECT_EQ(wall.row(100)[(640 + 5) * 4], 0);
    EXPECT_NE(readPng(out / "tile-0-0000.png").row(0)[0], 0);
}

}  // namespace
}  // namespace tessera
