// Wall descriptions: the example wall files, the parser's checks, display names, and who
// shows each tile when workers are gone.
#include <filesystem>
#include <random>

#include <gtest/gtest.h>

#include "util/error.h"
#include "wall/tile_owners.h"
#include "wall/wall_file.h"

namespace tessera {
namespace {

namespace fs = std::filesystem;

TEST(WallFile, TheExamplesInLaunchWallsAreValid)
{
    int files = 0;
    for (const auto& entry : fs::directory_iterator(fs::path(TESSERA_SOURCE_DIR) / "launch" / "walls")) {
        SCOPED_TRACE(entry.path().string());
        WallLayout wall = loadWallFile(entry.path());
        EXPECT_GE(wall.tiles(), 1u);
        EXPECT_TRUE(wall.windows.empty() || wall.windows.size() == wall.tiles());
        ++files;
    }
    EXPECT_GE(files, 4);
    WallLayout big = loadWallFile(fs::path(TESSERA_SOURCE_DIR) / "launch" / "walls" / "4x6-4k-six-screens.json");
    EXPECT_EQ(big.tiles(), 24u);
    EXPECT_EQ(big.screenWidth(), 6u * 3840 + 5 * 90);
    EXPECT_EQ(big.windowOf(5).display, ":0.1");
    EXPECT_EQ(big.windowOf(5).y, 2160);
}

TEST(WallFile, DefaultsAndBezels)
{
    WallLayout wall = parseWallFile(R"({"rows": 2, "columns": 3, "tile": [100, 50], "bezel": [10, 4]})", "w");
    EXPECT_EQ(wall.screenWidth(), 320u);
    EXPECT_EQ(wall.screenHeight(), 104u);
    EXPECT_EQ(wall.tile(3), (PixelRect{110, 54, 100, 50}));  // column 1, row 1
    EXPECT_EQ(wall.windowOf(3).x, 110);
    EXPECT_EQ(wall.windowOf(3).display, "");
}

TEST(WallFile, EveryProblemIsAnInputErrorNamingTheFile)
{
    for (const char* text : {
             "", "[]", "{}", R"({"rows": 1, "columns": 1})", R"({"rows": 0, "columns": 1, "tile": [100, 100]})",
             R"({"rows": 9, "columns": 9, "tile": [100, 100]})", R"({"rows": 1, "columns": 1, "tile": [8, 100]})",
             R"({"rows": 1, "columns": 1, "tile": [100]})", R"({"rows": 1, "columns": 1, "tile": [100, 1e9]})",
             R"({"rows": 1.5, "columns": 1, "tile": [100, 100]})", R"({"rows": 1, "columns": 2, "tile": [100, 100], "bezel": [-1, 0]})",
             R"({"rows": 1, "columns": 2, "tile": [100, 100], "tiles": [{}]})",
             R"({"rows": 1, "columns": 2, "tile": [100, 100], "tiles": [{"display": 3}, {}]})",
             R"({"rows": 1, "columns": 2, "tile": [100, 100], "tiles": [{"display": "x"}, {}]})",
             R"({"rows": 1, "columns": 2, "tile": [100, 100], "tiles": [{"position": [0, 99999]}, {}]})",
             R"({"rows": 1, "columns": 2, "tile": [100, 100], "tiles": [{"position": [0, 0]}, {"position": [99, 99]}]})",
             R"({"rows": 1, "columns": 2, "tile": [100, 100], "tiles": [{"size": 3}, {}]})",
             R"({"rows": 1, "columns": 2, "tile": [100, 100], "tiles": [{"host": 1}, {}]})",
             R"({"rows": 1, "columns": 2, "tile": [100, 100], "tiles": [{"host": ""}, {}]})",
             R"({"rows": 1, "columns": 2, "tile": [100, 100], "tiles": [{"host": "a b"}, {}]})",
             R"({"rows": 1, "columns": 2, "tile": [100, 100], "tiles": [{"host": "-np"}, {}]})",
             R"({"rows": 1, "columns": 2, "tile": [100, 100], "tiles": [{"host": "n1", "position": [0, 0]}, {"host": "n1", "position": [9, 9]}]})",
             R"({"rows": 1, "columns": 2, "tile": [100, 100], "colour": 1})"}) {
        SCOPED_TRACE(text);
        try {
            parseWallFile(text, "walls/broken.json");
            ADD_FAILURE() << "accepted";
        } catch (const InputError& e) {
            EXPECT_EQ(std::string(e.what()).rfind("walls/broken.json: ", 0), 0u) << e.what();
            EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos) << e.what();
        }
    }
    // Windows on different displays may share a position, and so may those of different machines.
    EXPECT_NO_THROW(parseWallFile(R"({"rows": 1, "columns": 2, "tile": [100, 100],
        "tiles": [{"display": ":0", "position": [0, 0]}, {"display": ":1", "position": [0, 0]}]})", "w"));
    WallLayout apart = parseWallFile(R"({"rows": 1, "columns": 2, "tile": [100, 100],
        "tiles": [{"host": "node1", "display": ":0"}, {"host": "node-2.example.org", "display": ":0", "position": [0, 0]}]})", "w");
    EXPECT_EQ(apart.windowOf(0).host, "node1");
    EXPECT_EQ(apart.windowOf(1).host, "node-2.example.org");
}

TEST(WallFile, DisplayNames)
{
    for (const char* good : {"", ":0", ":12", ":0.1", "host:0", "wall-node-3.example.org:1.2", "unix:0", "/tmp/launch-x/org:0"})
        EXPECT_TRUE(validDisplayName(good)) << good;
    for (const char* bad : {"0", ":", ":a", ":0.", ":0.x", "host", "a b:0", ":1234567"}) EXPECT_FALSE(validDisplayName(bad)) << bad;
}

// Over every set of live workers of small walls: each tile shown by a live worker, its own
// when that one lives, and the load spread evenly (at most one tile more than another).
TEST(TileOwners, EveryTileHasALiveOwnerAndTheLoadIsEven)
{
    for (WallLayout wall : {WallLayout{1, 2}, WallLayout{2, 2}, WallLayout{2, 3}, WallLayout{1, 5}, WallLayout{3, 3}}) {
        const uint32_t k = wall.tiles();
        for (uint64_t live = 1; live < (uint64_t(1) << k); ++live) {
            std::vector<uint32_t> owner = assignTiles(wall, live);
            std::vector<uint32_t> load(k, 0);
            for (uint32_t t = 0; t < k; ++t) {
                ASSERT_TRUE((live >> owner[t]) & 1) << "tile " << t << " shown by a dead worker";
                if ((live >> t) & 1) {
                    EXPECT_EQ(owner[t], t);
                }
                ++load[owner[t]];
            }
            uint32_t most = 0, least = k;
            for (uint32_t r = 0; r < k; ++r)
                if ((live >> r) & 1) {
                    most = std::max(most, load[r]);
                    least = std::min(least, load[r]);
                }
            EXPECT_LE(most - least, 1u) << "live mask " << live;
        }
    }
}

}  // namespace
}  // namespace tessera
