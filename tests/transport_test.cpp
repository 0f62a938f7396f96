// The shared-memory transport: the byte ring, the piece stream, and the barriers and frame
// exchange of several workers and a coordinator, run as threads and as forked processes;
// a killed worker, a stopped one that is fenced off and continued, membership changes.
// The thread runs are what the tsan preset checks for data races.
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <csignal>
#include <chrono>
#include <cstring>
#include <functional>
#include <memory>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "forked_child.h"
#include "transport_scenarios.h"
#include "transport/byte_ring.h"
#include "transport/exchange_segment.h"
#include "transport/piece_stream.h"
#include "transport/shm_transport.h"

namespace tessera {
namespace {

using namespace std::chrono_literals;

// How the participants of a test run: threads of this process, or forked processes.
enum class Mode { Threads, Processes };
std::string modeName(const ::testing::TestParamInfo<Mode>& info) { return info.param == Mode::Threads ? "Threads" : "Processes"; }
// ThreadSanitizer sees races between threads only: its build runs the thread variants.
#ifdef TESSERA_TSAN
const auto kModes = ::testing::Values(Mode::Threads);
#else
const auto kModes = ::testing::Values(Mode::Threads, Mode::Processes);
#endif

// Runs the bodies at the same time and returns their exit codes (an exception: kChildThrew).
std::vector<int> runTogether(Mode mode, const std::vector<std::function<int()>>& bodies)
{
    std::vector<int> codes(bodies.size(), -1);
    if (mode == Mode::Processes) {
        std::vector<std::unique_ptr<Child>> children;
        for (const auto& body : bodies) children.push_back(std::make_unique<Child>(body));
        for (size_t i = 0; i < children.size(); ++i) codes[i] = children[i]->wait();
        return codes;
    }
    std::vector<std::thread> threads;
    for (size_t i = 0; i < bodies.size(); ++i)
        threads.emplace_back([&, i] {
            try {
                codes[i] = bodies[i]();
            } catch (const std::exception& e) {
                std::fprintf(stderr, "participant %zu threw: %s\n", i, e.what());
                codes[i] = kChildThrew;
            }
        });
    for (std::thread& t : threads) t.join();
    return codes;
}

// --- ByteRing ----------------------------------------------------------------------------

struct RingMemory {
    alignas(64) std::atomic<uint64_t> produced{0};
    alignas(64) std::atomic<uint64_t> consumed{0};
    alignas(64) std::byte data[4096];
};

uint8_t streamByte(uint64_t i) { return uint8_t((i * 2654435761u) >> 13); }

class ByteRingStress : public ::testing::TestWithParam<Mode> {};

// Random chunk sizes on both ends, 8 MB through a 4 KiB ring: every byte arrives, in order.
TEST_P(ByteRingStress, EightMegabytesArriveInOrderThroughAFourKilobyteRing)
{
    SharedMapping memory(sizeof(RingMemory));
    auto* ring = new (memory.data()) RingMemory{};
    constexpr uint64_t kBytes = 8ull << 20;
    auto producer = [&] {
        ByteRingWriter writer(ring->data, sizeof ring->data, &ring->produced, &ring->consumed);
        std::mt19937 rng(1);
        for (uint64_t sent = 0; sent < kBytes;) {
            std::span<std::byte> room = writer.writable();
            if (room.empty()) {
                std::this_thread::yield();
                continue;
            }
            size_t n = std::min<size_t>({room.size(), size_t(kBytes - sent), size_t(1 + rng() % 3000)});
            for (size_t i = 0; i < n; ++i) room[i] = std::byte(streamByte(sent + i));
            writer.commit(n);
            sent += n;
        }
        return 0;
    };
    auto consumer = [&] {
        ByteRingReader reader(ring->data, sizeof ring->data, &ring->produced, &ring->consumed);
        std::mt19937 rng(2);
        for (uint64_t got = 0; got < kBytes;) {
            std::span<const std::byte> bytes = reader.readable();
            if (bytes.empty()) {
                std::this_thread::yield();
                continue;
            }
            size_t n = std::min<size_t>(bytes.size(), size_t(1 + rng() % 5000));
            for (size_t i = 0; i < n; ++i)
                if (uint8_t(bytes[i]) != streamByte(got + i)) return childFailure(1, "byte " + std::to_string(got + i) + " differs");
            reader.release(n);
            got += n;
        }
        return 0;
    };
    EXPECT_EQ(runTogether(GetParam(), {producer, consumer}), (std::vector<int>{0, 0}));
}

INSTANTIATE_TEST_SUITE_P(Modes, ByteRingStress, kModes, modeName);

TEST(ByteRing, ImpossibleCountersAreTransportErrors)
{
    RingMemory ring;
    ByteRingReader reader(ring.data, sizeof ring.data, &ring.produced, &ring.consumed);
    ring.produced.store(sizeof ring.data + 1);  // more than a ring ahead
    EXPECT_THROW(reader.readable(), TransportError);
    RingMemory other;
    ByteRingWriter writer(other.data, sizeof other.data, &other.produced, &other.consumed);
    other.consumed.store(10);  // the consumer claims bytes never written
    EXPECT_THROW(writer.writable(), TransportError);
}

// --- PieceStream -------------------------------------------------------------------------

// Streams one message through a ring, the two ends taking turns with random window sizes.
void streamThrough(PieceEncoder& encoder, PieceDecoder& decoder, std::mt19937& rng, size_t capacity)
{
    std::vector<std::byte> data(capacity);
    std::atomic<uint64_t> produced{0}, consumed{0};
    ByteRingWriter writer(data.data(), capacity, &produced, &consumed);
    ByteRingReader reader(data.data(), capacity, &produced, &consumed);
    for (int turns = 0; !(encoder.done() && decoder.done()); ++turns) {
        ASSERT_LT(turns, 1'000'000);
        if (rng() % 2) encoder.pump(writer);
        else decoder.pump(reader);
    }
}

TEST(PieceStream, RandomRectanglesLandWhereTheySay)
{
    std::mt19937 rng(7);
    const std::vector<PixelRect> tiles{{0, 0, 40, 30}, {40, 0, 40, 30}, {0, 30, 40, 30}};
    for (int round = 0; round < 200; ++round) {
        PixelRect source{uint32_t(rng() % 30), uint32_t(rng() % 20), 1 + uint32_t(rng() % 50), 1 + uint32_t(rng() % 40)};
        ImageRgba8 pixels = filledImage(source, round);
        std::vector<PixelRect> rects;
        for (const PixelRect& t : tiles)
            if (PixelRect r = intersect(source, t); !r.empty()) rects.push_back(r);
        std::vector<ImageRgba8> images(tiles.size(), ImageRgba8(40, 30));
        std::vector<ImageRgba8*> pointers;
        for (ImageRgba8& i : images) pointers.push_back(&i);
        std::vector<uint64_t> covered(tiles.size(), 0);
        PieceEncoder encoder;
        PieceDecoder decoder;
        encoder.start(ticketOf(3, uint64_t(round)), 2, rects, pixels, source);
        decoder.start(ticketOf(3, uint64_t(round)), 2, TileTargets{tiles, pointers, covered});
        streamThrough(encoder, decoder, rng, 64 + 64 * (rng() % 40));
        uint64_t area = 0;
        for (size_t t = 0; t < tiles.size(); ++t) {
            PixelRect part = intersect(source, tiles[t]);
            area += covered[t];
            EXPECT_EQ(covered[t], part.area());
            if (part.empty()) continue;
            ImageRgba8 got = crop(images[t], part.x - tiles[t].x, part.y - tiles[t].y, part.width, part.height);
            ASSERT_TRUE(imageIs(got, part, uint64_t(round))) << "round " << round << " tile " << t;
        }
        EXPECT_EQ(area, intersect(source, {0, 0, 80, 60}).area() - intersect(source, {40, 30, 40, 30}).area());
    }
}

TEST(PieceStream, MalformedMessagesAreTransportErrors)
{
    const std::vector<PixelRect> tiles{{0, 0, 16, 16}};
    ImageRgba8 image(16, 16);
    std::vector<ImageRgba8*> pointers{&image};
    ImageRgba8 source = filledImage({0, 0, 16, 16}, 0);
    std::vector<PixelRect> one{{2, 2, 4, 4}};
    std::mt19937 rng(3);
    auto deliver = [&](uint64_t sent_ticket, uint32_t sent_sender, const std::function<void(PieceHeader&)>& damage) {
        PieceEncoder encoder;
        encoder.start(sent_ticket, sent_sender, one, source, {0, 0, 16, 16});
        std::vector<std::byte> bytes(sizeof(PieceHeader) + 4 * 4 * 4);
        std::atomic<uint64_t> produced{0}, consumed{0};
        ByteRingWriter writer(bytes.data(), bytes.size(), &produced, &consumed);
        encoder.pump(writer);
        PieceHeader header;
        std::memcpy(&header, bytes.data(), sizeof header);
        damage(header);
        std::memcpy(bytes.data(), &header, sizeof header);
        ByteRingReader reader(bytes.data(), bytes.size(), &produced, &consumed);
        PieceDecoder decoder;
        decoder.start(ticketOf(0, 5), 1, TileTargets{tiles, pointers, {}});
        decoder.pump(reader);
    };
    EXPECT_NO_THROW(deliver(ticketOf(0, 5), 1, [](PieceHeader&) {}));
    EXPECT_THROW(deliver(ticketOf(0, 4), 1, [](PieceHeader&) {}), TransportError);  // another frame
    EXPECT_THROW(deliver(ticketOf(1, 5), 1, [](PieceHeader&) {}), TransportError);  // another epoch
    EXPECT_THROW(deliver(ticketOf(0, 5), 2, [](PieceHeader&) {}), TransportError);  // another sender
    EXPECT_THROW(deliver(ticketOf(0, 5), 1, [](PieceHeader& h) { h.magic ^= 1; }), TransportError);
    EXPECT_THROW(deliver(ticketOf(0, 5), 1, [](PieceHeader& h) { h.rect_count = kMaxRanks + 1; }), TransportError);
    EXPECT_THROW(deliver(ticketOf(0, 5), 1, [](PieceHeader& h) { h.rects[0].x = 14; }), TransportError);  // outside the tile
    EXPECT_THROW(deliver(ticketOf(0, 5), 1, [](PieceHeader& h) { h.rects[0].width = 0; }), TransportError);
    EXPECT_THROW(deliver(ticketOf(0, 5), 1, [](PieceHeader& h) { h.pixel_bytes += 4; }), TransportError);
}

// --- ShmTransport ------------------------------------------------------------------------

// The shared memory of a test run: the coordinator's published epoch and membership, then the
// exchange block.
struct World {
    alignas(64) std::atomic<uint64_t> epoch{0};
    alignas(64) std::atomic<uint64_t> sequence{0};  // a sequence lock around the two below
    std::atomic<uint64_t> words[sizeof(Membership) / 8] = {};  // a Membership
    std::atomic<uint64_t> frame{0};  // the coordinator's frame when it published: where the workers go on
};
static_assert(sizeof(Membership) % 8 == 0);

class TestRun {
public:
    TestRun(const TestWall& wall, uint64_t ring_bytes, std::chrono::milliseconds timeout = 10s)
        : wall_(wall),
          mapping_(64 * 1024 + ExchangeSegment::bytesFor(wall.workers(), ring_bytes))
    {
        world_ = new (mapping_.data()) World{};
        ExchangeSegment::initialize(exchange(), exchangeBytes(), wall.workers(), ring_bytes, timeout);
        ExchangeSegment segment(exchange(), exchangeBytes());
        for (uint32_t r = 0; r < wall.workers(); ++r) segment.prepareSlot(r, 0);
        publish(everyoneLive(wall.workers()));
    }

    void* exchange() const { return static_cast<std::byte*>(mapping_.data()) + 64 * 1024; }
    size_t exchangeBytes() const { return mapping_.size() - 64 * 1024; }
    World& world() const { return *world_; }

    // As the wall's coordinator does: the new membership with the frame to go on from (the
    // one it waits on; everyone has finished those before it).
    void publish(const Membership& m)
    {
        uint64_t words[sizeof(Membership) / 8];
        std::memcpy(words, &m, sizeof m);
        world_->sequence.fetch_add(1, std::memory_order_relaxed);
        for (size_t i = 0; i < std::size(words); ++i) world_->words[i].store(words[i], std::memory_order_release);
        world_->frame.store(coordinator_frame_, std::memory_order_release);
        world_->sequence.fetch_add(1, std::memory_order_release);
        world_->epoch.store(m.epoch, std::memory_order_release);
    }
    Membership membership(uint64_t* frame = nullptr) const
    {
        for (;;) {
            uint64_t s = world_->sequence.load(std::memory_order_acquire);
            uint64_t words[sizeof(Membership) / 8];
            for (size_t i = 0; i < std::size(words); ++i) words[i] = world_->words[i].load(std::memory_order_acquire);
            uint64_t f = world_->frame.load(std::memory_order_acquire);
            Membership m;
            std::memcpy(static_cast<void*>(&m), words, sizeof m);
            if (s % 2 == 0 && world_->sequence.load(std::memory_order_relaxed) == s) {
                if (frame) *frame = f;
                return m;
            }
        }
    }

    // A worker: frames [0, frames), following membership changes; returns 0 when every tile
    // it showed was right, 7 when it found itself no longer a member.
    int worker(uint32_t rank, uint32_t incarnation, uint64_t frames, const std::function<void(uint64_t)>& before_frame = {})
    {
        ShmTransport t(exchange(), exchangeBytes(), rank, incarnation, &world_->epoch);
        Membership m = membership();
        t.join(m);
        for (uint64_t f = 0; f < frames;) {
            if (before_frame) before_frame(f);
            try {
                runFrame(t, m, rank, f);
                ++f;
            } catch (const MembershipChanged&) {
                m = membership(&f);
                if (!m.isLive(rank) || m.incarnation[rank] != incarnation) return 7;
                t.join(m);
            }
        }
        return 0;
    }

    // The coordinator: Camera and Display of every frame; `watch` runs between its sleeps and
    // returns true when it changed the membership (the frame then starts again).
    int coordinator(uint64_t frames, const std::function<bool()>& watch = {})
    {
        bool moved = false;
        ShmTransport t(exchange(), exchangeBytes(), wall_.workers(), 0, nullptr, [&] {
            if (watch && watch()) {
                moved = true;
                throw MembershipChanged("test: membership changed");
            }
        });
        for (uint64_t f = 0; f < frames;) {
            coordinator_frame_ = f;
            t.join(membership());
            t.wakeEveryone();
            try {
                t.barrier(SyncPoint::Camera, f);
                t.barrier(SyncPoint::Display, f);
                ++f;
            } catch (const MembershipChanged&) {
            }
        }
        return moved ? 1 : 0;
    }

    ShmTransport coordinatorEnd() { return ShmTransport(exchange(), exchangeBytes(), wall_.workers(), 0, nullptr); }

private:
    void runFrame(ShmTransport& t, const Membership& m, uint32_t rank, uint64_t f) { runScenarioFrame(t, wall_, m, rank, f); }

    TestWall wall_;
    SharedMapping mapping_;
    World* world_;
    uint64_t coordinator_frame_ = 0;  // the coordinator's, in its own process
};

class Exchange : public ::testing::TestWithParam<Mode> {};

// Rings of 256 bytes against pieces of up to a whole tile (1.5 KiB): every message streams.
TEST_P(Exchange, WorkersAssembleEveryTileFromRandomRegionsThroughSmallRings)
{
    for (TestWall wall : {TestWall{1, 3, 24, 16}, TestWall{2, 3, 16, 12}, TestWall{1, 5, 12, 20}}) {
        SCOPED_TRACE(std::to_string(wall.rows) + "x" + std::to_string(wall.columns));
        TestRun run(wall, 256);
        constexpr uint64_t kFrames = 40;
        std::vector<std::function<int()>> bodies;
        for (uint32_t r = 0; r < wall.workers(); ++r) bodies.push_back([&run, r] { return run.worker(r, 0, kFrames); });
        bodies.push_back([&run] { return run.coordinator(kFrames); });
        std::vector<int> codes = runTogether(GetParam(), bodies);
        EXPECT_TRUE(std::all_of(codes.begin(), codes.end(), [](int c) { return c == 0; })) << ::testing::PrintToString(codes);
    }
}

// Nobody leaves a barrier before everyone arrived: each participant bumps its counter before
// arriving and checks the others' after leaving.
TEST_P(Exchange, NobodyPassesABarrierBeforeEveryoneArrived)
{
    TestWall wall{1, 4, 16, 16};
    TestRun run(wall, 256);
    SharedMapping counters(64 * 8);
    auto* count = static_cast<std::atomic<uint64_t>*>(counters.data());
    for (int i = 0; i < 5; ++i) new (&count[i * 8]) std::atomic<uint64_t>(0);
    constexpr uint64_t kRounds = 300;
    auto body = [&](uint32_t rank) {
        ShmTransport t(run.exchange(), run.exchangeBytes(), rank, 0, &run.world().epoch);
        t.join(run.membership());
        std::mt19937 rng(rank);
        for (uint64_t f = 0; f < kRounds; ++f) {
            if (rng() % 8 == 0) std::this_thread::sleep_for(std::chrono::microseconds(rng() % 300));
            count[rank * 8].store(f + 1, std::memory_order_relaxed);
            t.barrier(SyncPoint::Camera, f);
            for (uint32_t other = 0; other < 5; ++other)
                if (count[other * 8].load(std::memory_order_relaxed) < f + 1) return childFailure(1, "passed early");
            t.barrier(SyncPoint::Display, f);
        }
        return 0;
    };
    std::vector<std::function<int()>> bodies;
    for (uint32_t r = 0; r < 5; ++r) bodies.push_back([&body, r] { return body(r); });
    EXPECT_EQ(runTogether(GetParam(), bodies), std::vector<int>(5, 0));
}

INSTANTIATE_TEST_SUITE_P(Modes, Exchange, kModes, modeName);

// A worker that stops taking part: the coordinator publishes a membership without it, the
// survivors abandon the frame in flight and carry on with the tile shared out. Threads here;
// with real processes below.
TEST(Exchange, ANewMembershipEndsEveryWaitAndTheSurvivorsCarryOn)
{
    TestWall wall{1, 3, 24, 16};
    TestRun run(wall, 512);
    std::atomic<bool> stop_one{false};
    auto coordinator_watch = [&] {
        if (!stop_one.load()) return false;
        Membership m = run.membership();
        if (!m.isLive(1)) return false;
        m.live &= ~uint64_t(2);
        ++m.epoch;
        run.publish(m);
        return true;
    };
    std::vector<std::function<int()>> bodies{
        [&] { return run.worker(0, 0, 30); },
        [&] {
            // Worker 1 stops at frame 10 and never comes back (as a hung process would).
            return run.worker(1, 0, 30, [&](uint64_t f) {
                if (f == 10) {
                    stop_one = true;
                    throw std::runtime_error("stopped");
                }
            });
        },
        [&] { return run.worker(2, 0, 30); },
        [&] { return run.coordinator(30, coordinator_watch); }};
    std::vector<int> codes = runTogether(Mode::Threads, bodies);
    EXPECT_EQ(codes, (std::vector<int>{0, kChildThrew, 0, 1}));
}

#ifndef TESSERA_TSAN
// Real processes: worker 1 is killed mid-run; the coordinator notices the exit and drops it.
TEST(Exchange, AKilledWorkerIsDroppedAndTheOthersCompleteEveryFrame)
{
    TestWall wall{2, 2, 16, 16};
    TestRun run(wall, 256);
    constexpr uint64_t kFrames = 60;
    Child w0([&] { return run.worker(0, 0, kFrames); });
    Child w1([&] { return run.worker(1, 0, kFrames, [](uint64_t f) { if (f == 20) std::raise(SIGKILL); }); });
    Child w2([&] { return run.worker(2, 0, kFrames); });
    Child w3([&] { return run.worker(3, 0, kFrames); });
    int moved = run.coordinator(kFrames, [&] {
        if (!w1.poll()) return false;
        Membership m = run.membership();
        if (!m.isLive(1)) return false;
        m.live &= ~uint64_t(2);
        ++m.epoch;
        run.publish(m);
        return true;
    });
    EXPECT_EQ(moved, 1);
    EXPECT_EQ(w1.wait(), 128 + SIGKILL);
    EXPECT_EQ(w0.wait(), 0);
    EXPECT_EQ(w2.wait(), 0);
    EXPECT_EQ(w3.wait(), 0);
}

// The fence: worker 1 is stopped, declared dead by its heartbeat, and continued after the
// others moved on. It must notice and step aside without disturbing them (in the wall, its
// writes go to its own slot, which no member reads).
TEST(Exchange, AStoppedWorkerDeclaredDeadAndContinuedStepsAside)
{
    TestWall wall{1, 3, 24, 16};
    TestRun run(wall, 512);
    constexpr uint64_t kFrames = 80;
    auto slowly = [](uint64_t) { std::this_thread::sleep_for(5ms); };  // 80 frames in 0.4 s or more
    Child w0([&] { return run.worker(0, 0, kFrames, slowly); });
    Child w1([&] { return run.worker(1, 0, kFrames, slowly); });
    Child w2([&] { return run.worker(2, 0, kFrames, slowly); });
    ShmTransport view = run.coordinatorEnd();
    uint64_t beat = 0;
    auto changed = TestClock::now();
    bool stopped = false, declared = false;
    auto start = TestClock::now();
    int moved = run.coordinator(kFrames, [&] {
        if (!stopped && millisSince(start) > 100) {
            kill(w1.pid(), SIGSTOP);
            stopped = true;
            changed = TestClock::now();
        }
        if (!stopped || declared) return false;
        uint64_t now_beat = view.heartbeatOf(1, 0);
        if (now_beat != beat) {
            beat = now_beat;
            changed = TestClock::now();
            return false;
        }
        if (millisSince(changed) < 150) return false;
        Membership m = run.membership();
        m.live &= ~uint64_t(2);
        ++m.epoch;
        run.publish(m);
        declared = true;
        kill(w1.pid(), SIGCONT);  // it runs again, behind the fence
        return true;
    });
    EXPECT_EQ(moved, 1);
    EXPECT_TRUE(declared);
    EXPECT_EQ(w1.wait(), 7) << "the continued worker should have found itself no longer a member";
    EXPECT_EQ(w0.wait(), 0);
    EXPECT_EQ(w2.wait(), 0);
}
#endif

TEST(Exchange, WaitsTimeOutWithAClearMessageAndAbortReachesEveryone)
{
    TestWall wall{1, 2, 16, 16};
    TestRun run(wall, 256, 300ms);
    ShmTransport a(run.exchange(), run.exchangeBytes(), 0, 0, &run.world().epoch);
    a.join(run.membership());
    auto start = TestClock::now();
    std::string error = errorOf([&] { a.barrier(SyncPoint::Render, 0); });
    EXPECT_GE(millisSince(start), 290);
    EXPECT_NE(error.find("worker 0: timed out after 300 ms waiting for the render barrier of frame 0"), std::string::npos) << error;

    ShmTransport b(run.exchange(), run.exchangeBytes(), 1, 0, &run.world().epoch);
    b.join(run.membership());
    std::thread aborter([&] {
        std::this_thread::sleep_for(50ms);
        a.abort();
    });
    start = TestClock::now();
    error = errorOf([&] { b.barrier(SyncPoint::Render, 1); });
    aborter.join();
    EXPECT_LT(millisSince(start), 250);
    EXPECT_NE(error.find("aborted"), std::string::npos) << error;
    EXPECT_TRUE(b.aborted());
}

TEST(Exchange, AttachingChecksTheBlockAndTheSlot)
{
    TestWall wall{1, 2, 16, 16};
    TestRun run(wall, 256);
    EXPECT_THROW(ShmTransport(run.exchange(), run.exchangeBytes(), 5, 0, nullptr), TransportError);  // no such rank
    EXPECT_THROW(ShmTransport(run.exchange(), run.exchangeBytes(), 0, 1, nullptr), StaleView);       // not its incarnation
    EXPECT_THROW(ShmTransport(run.exchange(), 64, 0, 0, nullptr), TransportError);                   // truncated
    auto* header = static_cast<ExchangeHeader*>(run.exchange());
    header->version = 99;
    EXPECT_NE(errorOf([&] { ShmTransport(run.exchange(), run.exchangeBytes(), 0, 0, nullptr); }).find("version"), std::string::npos);
    header->version = kExchangeVersion;
    header->ranks = kMaxRanks + 1;
    EXPECT_THROW(ShmTransport(run.exchange(), run.exchangeBytes(), 0, 0, nullptr), TransportError);
}

TEST(Exchange, CallerMistakesAreCaughtBeforeWriting)
{
    TestWall wall{1, 3, 16, 16};
    TestRun run(wall, 256);
    ShmTransport t(run.exchange(), run.exchangeBytes(), 0, 0, &run.world().epoch);
    t.join(run.membership());
    ImageRgba8 pixels(8, 8);
    std::vector<PixelRect> none;
    // Not one message per live peer.
    std::vector<PiecesTo> only_one{{1, none}};
    EXPECT_THROW(t.exchange(0, only_one, pixels, {0, 0, 8, 8}, {}), std::invalid_argument);
    std::vector<PiecesTo> to_self{{0, none}, {1, none}, {2, none}};
    EXPECT_THROW(t.exchange(0, to_self, pixels, {0, 0, 8, 8}, {}), std::invalid_argument);
    std::vector<PixelRect> outside{{6, 6, 4, 4}};
    std::vector<PiecesTo> bad_rect{{1, outside}, {2, none}};
    EXPECT_THROW(t.exchange(0, bad_rect, pixels, {0, 0, 8, 8}, {}), std::invalid_argument);
    ShmTransport coordinator = run.coordinatorEnd();
    coordinator.join(run.membership());
    EXPECT_THROW(coordinator.barrier(SyncPoint::Render, 0), std::invalid_argument);
}

}  // namespace
}  // namespace tessera
