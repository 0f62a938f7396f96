// Window mode on a real X server: Xvfb (started here), every tile in its own borderless window
// presented by its worker through a Vulkan swapchain, and a screenshot of the X screen (xwd)
// that must equal the wall image of the same frame, bit for bit.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <thread>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "tessera_process.h"
#include "util/image.h"
#include "wall_runs.h"

namespace tessera {
namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;

// An Xvfb server of its own for the test, stopped at the end.
class VirtualDisplay {
public:
    VirtualDisplay(uint32_t width, uint32_t height) : number_(90 + int(getpid() % 500))
    {
        name_ = fmt::format(":{}", number_);
        pid_ = fork();
        if (pid_ == 0) {
            std::string screen = fmt::format("{}x{}x24", width, height);
            // -br: a black root, which is what the bezels of the wall image are.
            execlp("Xvfb", "Xvfb", name_.c_str(), "-screen", "0", screen.c_str(), "-br", "-nolisten", "tcp", "-noreset",
                   static_cast<char*>(nullptr));
            _exit(127);
        }
        fs::path socket = fmt::format("/tmp/.X11-unix/X{}", number_);
        for (int i = 0; i < 500 && !fs::exists(socket); ++i) std::this_thread::sleep_for(10ms);
        ready_ = fs::exists(socket);
    }
    ~VirtualDisplay()
    {
        if (pid_ > 0) {
            kill(pid_, SIGTERM);
            waitpid(pid_, nullptr, 0);
        }
    }
    bool ready() const { return ready_; }
    const std::string& name() const { return name_; }

private:
    int number_;
    std::string name_;
    pid_t pid_ = -1;
    bool ready_ = false;
};

uint32_t bigEndian(const uint8_t* p) { return uint32_t(p[0]) << 24 | uint32_t(p[1]) << 16 | uint32_t(p[2]) << 8 | p[3]; }

// An xwd dump of a 24-bit TrueColor screen as RGBA8 (alpha 255).
ImageRgba8 readXwd(const fs::path& file)
{
    std::string bytes = slurp(file);
    auto* data = reinterpret_cast<const uint8_t*>(bytes.data());
    if (bytes.size() < 100) throw std::runtime_error("xwd: file too short");
    auto field = [&](int i) { return bigEndian(data + 4 * i); };
    uint32_t header_size = field(0), format = field(2), width = field(4), height = field(5), byte_order = field(7);
    uint32_t bits_per_pixel = field(11), bytes_per_line = field(12), red_mask = field(14), green_mask = field(15),
             blue_mask = field(16), ncolors = field(19);
    if (format != 2 || bits_per_pixel != 32) throw std::runtime_error("xwd: not a 32-bit ZPixmap");
    size_t offset = header_size + size_t(ncolors) * 12;
    if (bytes.size() < offset + size_t(bytes_per_line) * height) throw std::runtime_error("xwd: truncated image");
    auto shift = [](uint32_t mask) { return mask ? __builtin_ctz(mask) : 0; };
    ImageRgba8 image(width, height);
    for (uint32_t y = 0; y < height; ++y)
        for (uint32_t x = 0; x < width; ++x) {
            const uint8_t* p = data + offset + size_t(y) * bytes_per_line + size_t(x) * 4;
            uint32_t v = byte_order == 0 ? (uint32_t(p[3]) << 24 | uint32_t(p[2]) << 16 | uint32_t(p[1]) << 8 | p[0]) : bigEndian(p);
            uint8_t* out = image.row(y) + size_t(x) * 4;
            out[0] = uint8_t((v & red_mask) >> shift(red_mask));
            out[1] = uint8_t((v & green_mask) >> shift(green_mask));
            out[2] = uint8_t((v & blue_mask) >> shift(blue_mask));
            out[3] = 255;
        }
    return image;
}

// Renders `wall` (RxC or a wall file) into windows on a fresh Xvfb screen, takes a screenshot
// while the last frame lingers, and compares it with the saved wall image of that frame.
void expectScreenshotEqualsWallImage(const std::vector<std::string>& wall_args, uint32_t screen_width, uint32_t screen_height,
                                     const std::string& label)
{
    VirtualDisplay display(screen_width, screen_height);
    ASSERT_TRUE(display.ready()) << "Xvfb did not start (Debian: xvfb, installed by launch/setup)";
    ScopedTempDir out("display-" + label);
    std::vector<std::string> args{"--log-level", "info", "render", "--scene", "plant:300K", "--display", "x11", "--frames",
                                  "3", "--linger", "20", "--out", out.string(), "--validation"};
    args.insert(args.end(), wall_args.begin(), wall_args.end());
    TesseraProcess run(args, {"DISPLAY=" + display.name()});
    ASSERT_TRUE(waitForLog(run, "keeping the last frame on the displays", 120s)) << run.err();
    std::this_thread::sleep_for(1s);  // the workers present right after the last display barrier
    fs::path shot = out / "screen.xwd";
    std::string command = fmt::format("xwd -root -silent -display {} -out {}", display.name(), shot.string());
    ASSERT_EQ(std::system(command.c_str()), 0) << command << " failed (Debian: x11-apps, installed by launch/setup)";
    kill(run.pid(), SIGINT);  // ends the linger early
    ProcessResult result = run.wait(60s);
    ASSERT_TRUE(result.exit_code == 0 || result.exit_code == 130) << result.err;
    ImageRgba8 screen = readXwd(shot);
    ImageRgba8 wall = readPng(out / "wall-0002.png");
    ASSERT_EQ(screen.width, wall.width);
    ASSERT_EQ(screen.height, wall.height);
    ImageDifference diff = compareImages(screen, wall);
    if (diff.differing_pixels != 0) writePng(out / "screen.png", screen);
    EXPECT_EQ(diff.differing_pixels, 0u) << label << ": the X screen differs from the wall image in " << diff.differing_pixels
                                         << " pixels (max delta " << diff.max_channel_delta << ")";
}

TEST(Display, TheXScreenShowsTheWallImageOnATwoByTwoWall)
{
    expectScreenshotEqualsWallImage({"--wall", "2x2", "--tile", "96x64"}, 192, 128, "2x2");
}

TEST(Display, TheXScreenShowsTheWallImageOnATwoByThreeWall)
{
    expectScreenshotEqualsWallImage({"--wall", "2x3", "--tile", "80x60"}, 240, 120, "2x3");
}

// Bezels: the picture continues behind them; the windows sit apart on the screen and the root
// between them is black, as the wall image's bezels are.
TEST(Display, AWallFileWithBezelsPlacesTheWindowsApart)
{
    ScopedTempDir dir("display-bezel-file");
    fs::path file = dir / "wall.json";
    std::ofstream(file) << R"({"rows": 2, "columns": 2, "tile": [80, 60], "bezel": [12, 8]})";
    expectScreenshotEqualsWallImage({"--wall", file.string()}, 172, 128, "bezels");
}

// A survivor shows a dead worker's tile in a window of its own at that tile's place (it can
// reach the same X display here): the screen stays the whole wall.
TEST(Display, ASurvivorShowsADeadWorkersTileInItsPlace)
{
    VirtualDisplay display(192, 128);
    ASSERT_TRUE(display.ready()) << "Xvfb did not start (Debian: xvfb, installed by launch/setup)";
    ScopedTempDir out("display-takeover");
    TesseraProcess run({"--log-level", "info", "render", "--scene", "plant:300K", "--display", "x11", "--wall", "2x2", "--tile",
                        "96x64", "--loop", "--restarts", "0", "--linger", "20", "--out", out.string(), "--validation"},
                       {"DISPLAY=" + display.name()});
    ASSERT_TRUE(waitForLog(run, "workers live)", 120s)) << run.err();
    pid_t victim = workerOfRank(run.pid(), 1);
    ASSERT_GT(victim, 0);
    ASSERT_EQ(kill(victim, SIGKILL), 0);
    ASSERT_TRUE(waitForLog(run, "tile 1: window 96x64 at 0,64", 60s)) << run.err();  // worker 0 opened tile 1's window
    std::this_thread::sleep_for(1s);
    kill(run.pid(), SIGTERM);  // ends the loop; the last frame lingers
    ASSERT_TRUE(waitForLog(run, "keeping the last frame on the displays", 60s)) << run.err();
    std::this_thread::sleep_for(1s);
    fs::path shot = out / "screen.xwd";
    std::string command = fmt::format("xwd -root -silent -display {} -out {}", display.name(), shot.string());
    ASSERT_EQ(std::system(command.c_str()), 0) << command;
    kill(run.pid(), SIGINT);  // ends the linger
    ProcessResult result = run.wait(60s);
    ASSERT_EQ(result.exit_code, 0) << result.err;
    std::string last;
    for (const auto& entry : fs::directory_iterator(out.path()))
        if (entry.path().filename().string().starts_with("wall-")) last = std::max(last, entry.path().filename().string());
    ASSERT_FALSE(last.empty()) << "the loop's last frame was not saved";
    ImageRgba8 screen = readXwd(shot), wall = readPng(out / last);
    ImageDifference diff = compareImages(screen, wall);
    if (diff.differing_pixels != 0) writePng(out / "screen.png", screen);
    EXPECT_EQ(diff.differing_pixels, 0u) << "the X screen differs from the wall image " << last;
    EXPECT_NE(result.out.find("faults: 1 survived"), std::string::npos) << result.out;
}

}  // namespace
}  // namespace tessera
