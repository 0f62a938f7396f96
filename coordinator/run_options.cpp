#include "run_options.h"

#include <charconv>
#include <cmath>
#include <filesystem>

#include <fmt/format.h>

#include "display_check.h"
#include "transport/membership.h"
#include "util/error.h"
#include "util/parse.h"
#include "wall/wall_file.h"

namespace tessera {

namespace {

// Without --tile the 1920x1080 screen is shared among the tiles, so that runs with
// different worker counts draw the same frame (strong scaling).
constexpr uint32_t kDefaultScreenWidth = 1920;
constexpr uint32_t kDefaultScreenHeight = 1080;
// Canvas arithmetic is exact in float below 2^24 pixels (scene/canvas.h).
constexpr uint64_t kMaxScreenSide = uint64_t(1) << 24;

}  // namespace

std::chrono::milliseconds secondsOption(double seconds, const char* option, double lo, double hi)
{
    if (!std::isfinite(seconds) || seconds < lo || seconds > hi)
        failInput("{} {}: must be between {} and {} seconds", option, seconds, lo, hi);
    return std::chrono::milliseconds(int64_t(std::llround(seconds * 1000.0)));
}

std::vector<uint32_t> parseDevices(const std::string& text, uint32_t workers)
{
    std::vector<uint32_t> devices;
    if (text.empty()) return devices;
    const char* p = text.data();
    const char* end = p + text.size();
    for (;;) {
        uint32_t value = 0;
        auto [next, ec] = std::from_chars(p, end, value);
        if (ec != std::errc() || (next != end && *next != ','))
            failInput("--device: expected device indices like 0,1,2, got '{}'", text);
        devices.push_back(value);
        if (next == end) break;
        p = next + 1;
    }
    if (devices.size() == 1) devices.assign(workers, devices[0]);
    if (devices.size() != workers)
        failInput("--device {}: names {} devices for {} workers (give one per worker, or one for all)", text, devices.size(), workers);
    return devices;
}

WallLayout wallFromOptions(const std::string& wall, const std::string& tile, uint32_t workers)
{
    WallLayout layout;
    const bool file = wall.ends_with(".json") || wall.find('/') != std::string::npos;
    if (file) {
        if (!tile.empty()) failInput("--tile and a wall file exclude each other: the file gives the tile size");
        layout = loadWallFile(wall);
    } else if (!wall.empty()) {
        auto [rows, columns] = parseExtent(wall, "--wall (rows x columns, or a wall file)");
        if (uint64_t(rows) * columns > kMaxWorkers)
            failInput("--wall {}: {} workers; Tessera runs 1 to {}", wall, uint64_t(rows) * columns, kMaxWorkers);
        layout.rows = rows;
        layout.columns = columns;
    } else {
        layout = defaultWallFor(workers == 0 ? 1 : workers);
    }
    if (workers != 0 && layout.workers() != workers)
        failInput("--wall {} has {} tiles but --workers is {}: one worker (one GPU) drives one tile", wall, layout.workers(), workers);
    if (!file) {
        if (!tile.empty()) {
            auto [w, h] = parseExtent(tile, "--tile");
            layout.tile_width = w;
            layout.tile_height = h;
        } else {
            layout.tile_width = kDefaultScreenWidth / layout.columns;
            layout.tile_height = kDefaultScreenHeight / layout.rows;
        }
    }
    return layout;
}

WallLayout wallForScreen(uint32_t workers, const std::string& screen, const char* option)
{
    auto [w, h] = parseExtent(screen, option);
    if (workers < 1 || workers > kMaxWorkers) failInput("--workers: {} workers; Tessera runs 1 to {}", workers, kMaxWorkers);
    WallLayout layout = defaultWallFor(workers);
    layout.tile_width = w / layout.columns;
    layout.tile_height = h / layout.rows;
    if (layout.tile_width < kMinTileSide || layout.tile_height < kMinTileSide)
        failInput("{} {}: {} workers on a {}x{} wall get tiles of {}x{}; tiles must be at least {}x{}", option, screen, workers,
                  layout.rows, layout.columns, layout.tile_width, layout.tile_height, kMinTileSide, kMinTileSide);
    return layout;
}

WallRunOptions headlessRun(const WallLayout& layout, uint64_t frames, const std::string& out_dir)
{
    WallRunOptions run;
    run.layout = layout;
    run.frames = frames;
    run.save_frames = FrameList::parse("none");
    run.out_dir = out_dir;
    return run;
}

void validateWallRun(const WallRunOptions& run)
{
    const WallLayout& l = run.layout;
    if (l.rows < 1 || l.columns < 1 || l.workers() > kMaxWorkers)
        failInput("--workers/--wall: {} workers; Tessera runs 1 to {}", uint64_t(l.rows) * l.columns, kMaxWorkers);
    if (l.tile_width < kMinTileSide || l.tile_height < kMinTileSide || l.tile_width > kMaxTileSide || l.tile_height > kMaxTileSide)
        failInput("--tile {}x{}: tiles must be {} to {} pixels a side", l.tile_width, l.tile_height, kMinTileSide, kMaxTileSide);
    if (l.screenWidth64() > kMaxScreenSide || l.screenHeight64() > kMaxScreenSide)
        failInput("the {}x{} screen is larger than {} pixels on a side", l.screenWidth64(), l.screenHeight64(), kMaxScreenSide);
    if (!l.windows.empty() && l.windows.size() != l.tiles())
        failInput("the wall names windows for {} of its {} tiles", l.windows.size(), l.tiles());
    if (!run.devices.empty() && run.devices.size() != l.workers())
        failInput("--device: {} devices for {} workers", run.devices.size(), l.workers());
    if (!run.loop && run.frames == 0) failInput("--frames: must be at least 1");
    if (run.frames > kMaxTicketFrame) failInput("--frames {}: at most {}", run.frames, kMaxTicketFrame);
    if (!run.loop && run.save_frames.largestNamed() >= run.frames)
        failInput("--save-frames: frame {} is past the run's last frame {}", run.save_frames.largestNamed(), run.frames - 1);
    if (!(run.max_error_pixels >= 0.0 && run.max_error_pixels <= 1e6))
        failInput("--max-error {}: must be between 0 and 1000000 pixels", run.max_error_pixels);
    if (run.balance.strip_count < 2) failInput("--strips {}: at least 2", run.balance.strip_count);
    if (!(run.balance.time_damping > 0.0 && run.balance.time_damping <= 1.0))
        failInput("--damping {}: must be in (0, 1]", run.balance.time_damping);
    if (run.balance_threads > 256) failInput("--balance-threads {}: at most 256", run.balance_threads);
    if (run.timeout.count() < 10 || run.timeout.count() > 86'400'000)
        failInput("--sync-timeout: must be between 0.01 and 86400 seconds");
    if (run.hang_timeout.count() < 100 || run.hang_timeout >= run.timeout)
        failInput("--hang-timeout {:.3f}: must be at least 0.1 seconds and below --sync-timeout ({:.3f})",
                  double(run.hang_timeout.count()) / 1e3, double(run.timeout.count()) / 1e3);
    if (run.restarts > 1000) failInput("--restarts {}: at most 1000", run.restarts);
    if (!(run.linger_s >= 0.0 && run.linger_s <= 86400.0)) failInput("--linger {}: must be between 0 and 86400 seconds", run.linger_s);
    std::error_code ec;
    if (run.out_dir.empty() || !std::filesystem::is_directory(run.out_dir, ec))
        failInput("--out {}: is not a directory", run.out_dir);
    if (run.display == DisplayMode::X11) checkDisplaysReachable(l, run.across_machines);
}

}  // namespace tessera
