#include "bench_exchange.h"

#include <sys/mman.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <numeric>
#include <vector>

#include <fmt/format.h>
#include <mpi.h>
#include <spdlog/spdlog.h>

#include "run_options.h"
#include "transport/exchange_segment.h"
#include "transport/mpi_transport.h"
#include "transport/shm_transport.h"
#include "util/error.h"
#include "util/statistics.h"
#include "util/time.h"

namespace tessera {

namespace {

struct BenchExchangeOptions {
    std::string wall = "2x2";
    std::string tile = "1920x1080";
    uint64_t frames = 60;
    std::string transport = "shm";
    double share = 0.25;  // of a tile's width that each region reaches into the next column's tile
};

// Worker w's region: its tile, moved right by `share` of a tile (the first column's reaching
// back to the screen's left edge, the last's to its right edge), so that each worker sends
// that strip to the worker of the next column, as a balanced wall's regions reach into their
// neighbours' tiles. Bezels aside, the regions tile the screen.
std::vector<PixelRect> shiftedRegions(const WallLayout& wall, double share)
{
    const uint32_t shift = uint32_t(double(wall.tile_width) * share);
    std::vector<PixelRect> regions;
    for (uint32_t t = 0; t < wall.tiles(); ++t) {
        PixelRect tile = wall.tile(t);
        const uint32_t column = t / wall.rows;
        uint32_t x0 = column == 0 ? tile.x : tile.x + shift;
        uint32_t x1 = column + 1 == wall.columns ? tile.x + tile.width : tile.x + tile.width + shift + wall.bezel_x;
        regions.push_back({x0, tile.y, x1 - x0, tile.height});
    }
    return regions;
}

// Per frame, what one worker measured.
struct WorkerSample {
    double exchange_ms;
    uint64_t bytes_sent;
    uint64_t bytes_between_nodes;
};

// A worker's frames: the three barriers, and between the second and third the exchange, timed.
void workerFrames(Transport& transport, const WallLayout& wall, const std::vector<PixelRect>& regions, uint32_t rank,
                  uint64_t frames, WorkerSample* samples)
{
    transport.join(everyoneLive(wall.tiles()));
    const PixelRect region = regions[rank];
    ImageRgba8 image(region.width, region.height);
    std::fill(image.pixels.begin(), image.pixels.end(), uint8_t(rank * 37 + 1));
    std::vector<std::vector<PixelRect>> rects(wall.tiles());
    for (uint32_t t = 0; t < wall.tiles(); ++t) {
        PixelRect piece = intersect(region, wall.tile(t));
        if (t != rank && !piece.empty()) rects[t].push_back(piece);
    }
    std::vector<PiecesTo> outgoing;
    for (uint32_t p = 0; p < wall.tiles(); ++p)
        if (p != rank) outgoing.push_back({p, rects[p]});
    const std::vector<PixelRect> tiles{wall.tile(rank)};
    ImageRgba8 tile_image(wall.tile_width, wall.tile_height);
    std::vector<ImageRgba8*> targets{&tile_image};
    for (uint64_t f = 0; f < frames; ++f) {
        transport.barrier(SyncPoint::Camera, f);
        transport.barrier(SyncPoint::Render, f);
        auto start = SteadyClock::now();
        ExchangeStats stats = transport.exchange(f, outgoing, image, region, TileTargets{tiles, targets, {}});
        samples[f] = {msSince(start), stats.bytes_sent, stats.bytes_sent_between_nodes};
        transport.barrier(SyncPoint::Display, f);
    }
}

void coordinatorFrames(Transport& transport, uint32_t workers, uint64_t frames)
{
    transport.join(everyoneLive(workers));
    for (uint64_t f = 0; f < frames; ++f) {
        transport.barrier(SyncPoint::Camera, f);
        transport.barrier(SyncPoint::Display, f);
    }
}

// Shared memory: K forked workers and this process as the coordinator. The samples come back
// through a shared anonymous mapping.
std::vector<WorkerSample> runShm(const WallLayout& wall, const std::vector<PixelRect>& regions, uint64_t frames)
{
    const uint32_t k = wall.tiles();
    const uint64_t ring = ringBytesFor(k, uint64_t(wall.tile_width) * wall.tile_height * 4);
    const size_t exchange_bytes = ExchangeSegment::bytesFor(k, ring);
    const size_t sample_bytes = sizeof(WorkerSample) * k * frames;
    const size_t total = exchange_bytes + sample_bytes + 64;
    void* memory = mmap(nullptr, total, PROT_READ | PROT_WRITE, MAP_SHARED | MAP_ANONYMOUS, -1, 0);
    if (memory == MAP_FAILED) throw std::runtime_error("bench exchange: cannot map its shared memory");
    std::unique_ptr<void, std::function<void(void*)>> unmap(memory, [total](void* p) { munmap(p, total); });
    ExchangeSegment::initialize(memory, exchange_bytes, k, ring, std::chrono::seconds(60));
    ExchangeSegment segment(memory, exchange_bytes);
    for (uint32_t r = 0; r < k; ++r) segment.prepareSlot(r, 0);
    auto* epoch = new (static_cast<std::byte*>(memory) + exchange_bytes) std::atomic<uint64_t>(0);
    auto* samples = reinterpret_cast<WorkerSample*>(static_cast<std::byte*>(memory) + exchange_bytes + 64);
    std::vector<pid_t> children;
    for (uint32_t r = 0; r < k; ++r) {
        pid_t pid = fork();
        if (pid < 0) throw std::runtime_error("bench exchange: fork failed");
        if (pid == 0) {
            int code = 0;
            try {
                ShmTransport t(memory, exchange_bytes, r, 0, epoch);
                workerFrames(t, wall, regions, r, frames, samples + size_t(r) * frames);
            } catch (const std::exception& e) {
                std::fprintf(stderr, "bench exchange: worker %u: %s\n", r, e.what());
                code = 1;
            }
            _exit(code);
        }
        children.push_back(pid);
    }
    std::string failure;
    try {
        ShmTransport t(memory, exchange_bytes, k, 0, nullptr);
        coordinatorFrames(t, k, frames);
    } catch (const std::exception& e) {
        failure = e.what();
    }
    for (pid_t pid : children) {
        int status = 0;
        while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
        }
        if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) failure = failure.empty() ? "a worker failed" : failure;
    }
    if (!failure.empty()) throw std::runtime_error("bench exchange: " + failure);
    return std::vector<WorkerSample>(samples, samples + size_t(k) * frames);
}

// MPI: this process is one rank of mpirun's K + 1; rank 0 gathers the samples.
std::vector<WorkerSample> runMpi(const WallLayout& wall, const std::vector<PixelRect>& regions, uint64_t frames, bool& report)
{
    int initialized = 0;
    MPI_Initialized(&initialized);
    if (!initialized) {
        int provided = 0;
        MPI_Init_thread(nullptr, nullptr, MPI_THREAD_FUNNELED, &provided);
    }
    int rank = 0, size = 0;
    MPI_Comm_rank(MPI_COMM_WORLD, &rank);
    MPI_Comm_size(MPI_COMM_WORLD, &size);
    const uint32_t k = wall.tiles();
    if (uint64_t(size) != uint64_t(k) + 1) {
        MPI_Finalize();
        failInput("--transport mpi: a {}-tile wall needs mpirun -np {} (a coordinator and a rank per worker), not {}", k, k + 1, size);
    }
    std::vector<WorkerSample> mine(frames), all;
    {
        MpiTransport t(MPI_COMM_WORLD, k, rank == 0 ? k : uint32_t(rank - 1), std::chrono::seconds(60));
        if (rank == 0) coordinatorFrames(t, k, frames);
        else workerFrames(t, wall, regions, uint32_t(rank - 1), frames, mine.data());
    }
    // Rank 0's own row is empty: it is the coordinator.
    std::vector<WorkerSample> gathered(size_t(size) * frames);
    MPI_Gather(mine.data(), int(frames * sizeof(WorkerSample)), MPI_BYTE, gathered.data(), int(frames * sizeof(WorkerSample)), MPI_BYTE, 0,
               MPI_COMM_WORLD);
    report = rank == 0;
    MPI_Finalize();
    if (report) all.assign(gathered.begin() + std::ptrdiff_t(frames), gathered.end());
    return all;
}

void benchExchange(const BenchExchangeOptions& options)
{
    if (options.transport != "shm" && options.transport != "mpi") failInput("--transport {}: shm or mpi", options.transport);
    if (!(options.share >= 0.0 && options.share <= 1.0)) failInput("--share {}: 0 to 1 of a tile", options.share);
    if (options.frames == 0 || options.frames > 100000) failInput("--frames {}: 1 to 100000", options.frames);
    WallLayout wall = wallFromOptions(options.wall, options.tile, 0);
    if (wall.tiles() < 2) failInput("--wall {}: the exchange needs two workers or more", options.wall);
    const std::vector<PixelRect> regions = shiftedRegions(wall, options.share);
    bool report = true;
    std::vector<WorkerSample> samples = options.transport == "shm" ? runShm(wall, regions, options.frames)
                                                                   : runMpi(wall, regions, options.frames, report);
    if (!report) return;
    // A frame's exchange takes as long as its slowest worker's; the first frame warms up.
    std::vector<double> frame_ms;
    uint64_t bytes = 0, between = 0;
    for (uint64_t f = options.frames > 1 ? 1 : 0; f < options.frames; ++f) {
        double slowest = 0.0;
        uint64_t sent = 0, remote = 0;
        for (uint32_t w = 0; w < wall.tiles(); ++w) {
            const WorkerSample& sample = samples[size_t(w) * options.frames + f];
            slowest = std::max(slowest, sample.exchange_ms);
            sent += sample.bytes_sent;
            remote += sample.bytes_between_nodes;
        }
        frame_ms.push_back(slowest);
        bytes = sent;
        between = remote;
    }
    const char* btl = std::getenv("OMPI_MCA_btl");
    double median = percentile(frame_ms, 0.5);
    fmt::print("exchange transport={}{} wall={}x{} tile={}x{} share={:.2f} frames={} mb_per_frame={:.2f} "
               "mb_between_machines_per_frame={:.2f} median_ms={:.2f} p90_ms={:.2f} gb_per_s={:.2f}\n",
               options.transport, options.transport == "mpi" && btl ? fmt::format("(btl {})", btl) : std::string(), wall.rows,
               wall.columns, wall.tile_width, wall.tile_height, options.share, options.frames, double(bytes) / 1e6,
               double(between) / 1e6, median, percentile(frame_ms, 0.9), double(bytes) / (median * 1e6));
}

}  // namespace

void addBenchExchangeCommand(CLI::App& bench)
{
    auto options = std::make_shared<BenchExchangeOptions>();
    CLI::App* exchange = bench.add_subcommand("exchange", "The frame exchange alone, through shared memory or MPI (under mpirun)");
    exchange->add_option("--wall", options->wall, "RxC tiles")->capture_default_str();
    exchange->add_option("--tile", options->tile, "WxH of a tile")->capture_default_str();
    exchange->add_option("--frames", options->frames, "Frames exchanged (the first one warms up)")->capture_default_str();
    exchange->add_option("--transport", options->transport, "shm (forked workers) or mpi (run under mpirun -np K+1)")->capture_default_str();
    exchange->add_option("--share", options->share, "Share of a tile's width each region reaches into the next column's tile")
        ->capture_default_str();
    exchange->callback([options] { benchExchange(*options); });
}

}  // namespace tessera
