// The shared-memory transport with real processes: segments, the SPSC ring, the barrier and
// the frame exchange of three forked workers and a coordinator, including a killed worker.
// Children never use gtest: they report through their exit code (and stderr) and _exit().
#include <signal.h>
#include <sys/mman.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <functional>
#include <memory>
#include <optional>
#include <random>
#include <regex>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "transport/ring_buffer.h"
#include "transport/shared_barrier.h"
#include "transport/shared_segment.h"
#include "transport/shm_transport.h"

namespace tessera {
namespace {

using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

constexpr int kChildThrew = 100;

// Anonymous shared memory, inherited by forked children at the same address.
class SharedMapping {
public:
    explicit SharedMapping(size_t bytes) : bytes_(bytes)
    {
        data_ = mmap(nullptr, bytes, PROT_READ | PROT_WRITE, MAP_SHARED | MAP_ANONYMOUS, -1, 0);
        if (data_ == MAP_FAILED) throw std::runtime_error("mmap failed");
    }
    ~SharedMapping() { munmap(data_, bytes_); }
    SharedMapping(const SharedMapping&) = delete;
    SharedMapping& operator=(const SharedMapping&) = delete;
    void* data() const { return data_; }
    size_t size() const { return bytes_; }

private:
    void* data_;
    size_t bytes_;
};

// A forked process running `body`; its return value is the exit code. A child still
// running when the object goes (a failed test) is killed, so nothing is left behind.
class Child {
public:
    explicit Child(const std::function<int()>& body)
    {
        std::fflush(nullptr);  // nothing buffered twice
        pid_ = fork();
        if (pid_ < 0) throw std::runtime_error("fork failed");
        if (pid_ == 0) {
            int code = kChildThrew;
            try {
                code = body();
            } catch (const std::exception& e) {
                std::fprintf(stderr, "child %d threw: %s\n", getpid(), e.what());
            }
            _exit(code);
        }
    }
    ~Child()
    {
        if (!status_) {
            ::kill(pid_, SIGKILL);
            wait();
        }
    }
    Child(const Child&) = delete;
    Child& operator=(const Child&) = delete;

    pid_t pid() const { return pid_; }
    void kill() const { ::kill(pid_, SIGKILL); }
    // Exit code, or 128 + signal number.
    int wait()
    {
        while (!status_) {
            int status = 0;
            if (waitpid(pid_, &status, 0) == pid_) status_ = decode(status);
        }
        return *status_;
    }
    // Like wait() but without blocking: nothing while the child runs.
    std::optional<int> poll()
    {
        int status = 0;
        if (!status_ && waitpid(pid_, &status, WNOHANG) == pid_) status_ = decode(status);
        return status_;
    }

private:
    static int decode(int status) { return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status); }

    pid_t pid_;
    std::optional<int> status_;
};

// In a child: prints what failed and gives the exit code.
int childFailure(int code, const std::string& what)
{
    std::fprintf(stderr, "child %d: %s\n", getpid(), what.c_str());
    return code;
}

template <typename F>
std::string errorOf(F&& f)
{
    try {
        f();
    } catch (const std::exception& e) {
        return e.what();
    }
    return "(no exception)";
}

long millisSince(Clock::time_point start)
{
    return long(std::chrono::duration_cast<std::chrono::milliseconds>(Clock::now() - start).count());
}

bool segmentExists(const std::string& name) { return access(("/dev/shm/" + name).c_str(), F_OK) == 0; }

// --- SharedSegment ---------------------------------------------------------------------

TEST(SharedSegment, NameCarriesPidAndRole)
{
    std::string name = uniqueSegmentName("frames");
    EXPECT_TRUE(std::regex_match(name, std::regex("tessera-" + std::to_string(getpid()) + "-frames-[0-9a-f]{8}"))) << name;
    EXPECT_NE(name, uniqueSegmentName("frames"));
}

TEST(SharedSegment, ReaderInAnotherProcessSeesTheWritersData)
{
    SegmentOwner owner;
    std::string name = uniqueSegmentName("test");
    SharedSegment segment = owner.create(name, 100'000);
    EXPECT_EQ(segment.size(), 100'000u);
    EXPECT_EQ(segment.name(), name);
    auto* bytes = static_cast<uint8_t*>(segment.data());
    for (size_t i = 0; i < 99'999; ++i) bytes[i] = uint8_t(i * 7 + 1);

    Child child([&] {
        SharedSegment reader = SharedSegment::open(name, SharedSegment::Access::ReadOnly);
        if (reader.size() != 100'000) return childFailure(1, "size " + std::to_string(reader.size()));
        const auto* seen = static_cast<const uint8_t*>(reader.data());
        for (size_t i = 0; i < 99'999; ++i)
            if (seen[i] != uint8_t(i * 7 + 1)) return childFailure(2, "byte " + std::to_string(i));
        SharedSegment writer = SharedSegment::open(name, SharedSegment::Access::ReadWrite);
        static_cast<uint8_t*>(writer.data())[99'999] = 0xab;  // the reply
        return 0;
    });
    ASSERT_EQ(child.wait(), 0);
    EXPECT_EQ(bytes[99'999], 0xab);
}

TEST(SharedSegment, ReadOnlyMappingCannotBeWritten)
{
    SegmentOwner owner;
    std::string name = uniqueSegmentName("test");
    owner.create(name, 4096);
    Child child([&] {
        SharedSegment reader = SharedSegment::open(name, SharedSegment::Access::ReadOnly);
        signal(SIGSEGV, SIG_DFL);  // die of the fault, also under AddressSanitizer
        static_cast<volatile uint8_t*>(reader.data())[0] = 1;
        return 0;
    });
    EXPECT_EQ(child.wait(), 128 + SIGSEGV);
}

TEST(SharedSegment, CreatingAnExistingNameFailsNamingIt)
{
    SegmentOwner owner;
    std::string name = uniqueSegmentName("test");
    owner.create(name, 4096);
    std::string error = errorOf([&] { SharedSegment::create(name, 4096); });
    EXPECT_NE(error.find(name), std::string::npos) << error;
    EXPECT_NE(error.find("File exists"), std::string::npos) << error;
    EXPECT_THROW(SharedSegment::create(name, 4096), TransportError);
}

TEST(SharedSegment, OpeningAMissingNameFailsNamingIt)
{
    std::string name = uniqueSegmentName("missing");
    std::string error = errorOf([&] { SharedSegment::open(name, SharedSegment::Access::ReadOnly); });
    EXPECT_NE(error.find(name), std::string::npos) << error;
    EXPECT_NE(error.find("No such file"), std::string::npos) << error;
}

TEST(SharedSegment, BadNamesAndSizesAreRejected)
{
    EXPECT_THROW(SharedSegment::create("tessera-a/b", 4096), TransportError);
    EXPECT_THROW(SharedSegment::create("", 4096), TransportError);
    EXPECT_THROW(SharedSegment::create(uniqueSegmentName("test"), 0), TransportError);
}

TEST(SharedSegment, OwnerRemovesItsSegmentsAndMappingsOutliveTheName)
{
    std::string name = uniqueSegmentName("test");
    std::optional<SharedSegment> segment;
    {
        SegmentOwner owner;
        segment = owner.create(name, 4096);
        static_cast<uint8_t*>(segment->data())[0] = 42;
        SegmentOwner moved = std::move(owner);
        EXPECT_TRUE(segmentExists(name));
    }
    EXPECT_FALSE(segmentExists(name));
    EXPECT_EQ(static_cast<uint8_t*>(segment->data())[0], 42);
}

TEST(SharedSegment, StaleSegmentsOfDeadProcessesAreRemoved)
{
    Child dead([] { return 0; });
    ASSERT_EQ(dead.wait(), 0);
    std::string stale = "tessera-" + std::to_string(dead.pid()) + "-test-deadbeef";
    std::string live = uniqueSegmentName("test");
    SegmentOwner owner;
    owner.create(stale, 4096);
    owner.create(live, 4096);

    EXPECT_GE(removeStaleSegments(), 1u);  // other runs may have left some too
    EXPECT_FALSE(segmentExists(stale));
    EXPECT_TRUE(segmentExists(live));
}

// --- RingBuffer ------------------------------------------------------------------------

// A message: sequence number, size, checksum, then a payload every byte of which follows
// from the sequence number.
struct MessageHead {
    uint64_t sequence;
    uint32_t bytes;
    uint32_t checksum;
};

uint8_t payloadByte(uint64_t sequence, size_t i) { return uint8_t(sequence * 131 + i * 7 + (i >> 8)); }

uint32_t checksum(const std::byte* data, size_t bytes)
{
    uint32_t hash = 2166136261u;  // FNV-1a
    for (size_t i = 0; i < bytes; ++i) hash = (hash ^ uint32_t(data[i])) * 16777619u;
    return hash;
}

size_t messageSize(uint64_t sequence, size_t slot_bytes)
{
    uint64_t mixed = sequence * 0x9e3779b97f4a7c15ull;
    return sizeof(MessageHead) + size_t((mixed >> 40) % (slot_bytes - sizeof(MessageHead) + 1));
}

class RingStress : public ::testing::TestWithParam<uint32_t> {};

TEST_P(RingStress, TwentyThousandMessagesArriveInOrderAndIntact)
{
    constexpr uint64_t kMessages = 20'000;
    constexpr size_t kSlotBytes = 4096;
    uint32_t slots = GetParam();
    SharedMapping memory(RingBuffer::bytesFor(slots, kSlotBytes));
    RingBuffer::initialize(memory.data(), slots, kSlotBytes);
    WaitContext context;

    Child producer([&] {
        RingBuffer ring(memory.data());
        for (uint64_t sequence = 0; sequence < kMessages; ++sequence) {
            std::span<std::byte> slot = ring.beginWrite(5s, context);
            if (slot.size() != kSlotBytes) return childFailure(1, "slot size");
            size_t bytes = messageSize(sequence, kSlotBytes);
            std::byte* payload = slot.data() + sizeof(MessageHead);
            for (size_t i = 0; i < bytes - sizeof(MessageHead); ++i) payload[i] = std::byte(payloadByte(sequence, i));
            MessageHead head{sequence, uint32_t(bytes), checksum(payload, bytes - sizeof(MessageHead))};
            std::memcpy(slot.data(), &head, sizeof(head));
            ring.commitWrite(bytes);
        }
        return 0;
    });

    RingBuffer ring(memory.data());
    uint64_t bad = 0;
    for (uint64_t sequence = 0; sequence < kMessages; ++sequence) {
        // Now and then the consumer dawdles, so that the producer fills the ring and blocks.
        if (sequence % 1000 == 999) std::this_thread::sleep_for(3ms);
        std::span<const std::byte> message = ring.beginRead(5s, context);
        MessageHead head;
        ASSERT_GE(message.size(), sizeof(head));
        std::memcpy(&head, message.data(), sizeof(head));
        ASSERT_EQ(head.sequence, sequence);
        ASSERT_EQ(message.size(), messageSize(sequence, kSlotBytes));
        ASSERT_EQ(head.bytes, message.size());
        const std::byte* payload = message.data() + sizeof(head);
        size_t payload_bytes = message.size() - sizeof(head);
        ASSERT_EQ(head.checksum, checksum(payload, payload_bytes)) << "message " << sequence;
        for (size_t i = 0; i < payload_bytes; ++i) bad += uint8_t(payload[i]) != payloadByte(sequence, i);
        ring.endRead();
    }
    EXPECT_EQ(bad, 0u);
    EXPECT_EQ(producer.wait(), 0);
}

INSTANTIATE_TEST_SUITE_P(Slots, RingStress, ::testing::Values(2u, 3u));

TEST(RingBuffer, ProducerBlocksOnAFullRingUntilTheConsumerReads)
{
    SharedMapping memory(RingBuffer::bytesFor(2, 64));
    RingBuffer::initialize(memory.data(), 2, 64);
    auto* header = static_cast<RingHeader*>(memory.data());
    Child producer([&] {
        RingBuffer ring(memory.data());
        for (int i = 0; i < 5; ++i) {
            ring.beginWrite(10s, {});
            ring.commitWrite(8);
        }
        return 0;
    });
    // The producer gets two messages in, never a third, while nobody reads.
    auto start = Clock::now();
    while (header->head.load() < 2 && Clock::now() - start < 10s) std::this_thread::sleep_for(1ms);
    std::this_thread::sleep_for(100ms);
    EXPECT_EQ(header->head.load(), 2u);
    EXPECT_FALSE(producer.poll().has_value());

    RingBuffer ring(memory.data());
    for (int i = 0; i < 5; ++i) {
        EXPECT_EQ(ring.beginRead(10s, {}).size(), 8u);
        ring.endRead();
    }
    EXPECT_EQ(producer.wait(), 0);
}

TEST(RingBuffer, WaitsTimeOutWithAClearMessage)
{
    SharedMapping memory(RingBuffer::bytesFor(2, 64));
    RingBuffer::initialize(memory.data(), 2, 64);
    RingBuffer ring(memory.data(), "ring 1->2");

    auto start = Clock::now();
    std::string error = errorOf([&] { ring.beginRead(100ms, {}); });
    EXPECT_GE(millisSince(start), 100);
    EXPECT_EQ(error, "ring 1->2: timed out after 100 ms waiting for data (sender not writing)");

    for (int i = 0; i < 2; ++i) {
        ring.beginWrite(100ms, {});
        ring.commitWrite(1);
    }
    error = errorOf([&] { ring.beginWrite(100ms, {}); });
    EXPECT_EQ(error, "ring 1->2: timed out after 100 ms waiting for space (receiver not reading)");
    EXPECT_THROW(ring.beginWrite(10ms, {}), SyncError);
}

TEST(RingBuffer, AbortAndPollEndAWait)
{
    SharedMapping memory(RingBuffer::bytesFor(2, 64));
    RingBuffer::initialize(memory.data(), 2, 64);
    RingBuffer ring(memory.data());
    std::atomic<uint32_t> abort_flag{1};
    auto start = Clock::now();
    std::string error = errorOf([&] { ring.beginRead(10s, {&abort_flag, {}}); });
    EXPECT_NE(error.find("aborted"), std::string::npos) << error;
    EXPECT_LT(millisSince(start), 5000);

    int polls = 0;
    WaitContext polling{nullptr, [&] {
                            if (++polls == 3) throw std::runtime_error("coordinator gone");
                        }};
    EXPECT_EQ(errorOf([&] { ring.beginRead(10s, polling); }), "coordinator gone");
    EXPECT_EQ(polls, 3);
}

TEST(RingBuffer, AttachingToSomethingElseFails)
{
    SharedMapping memory(RingBuffer::bytesFor(2, 64));
    EXPECT_THROW(RingBuffer ring(memory.data()), TransportError);  // all zero: no magic
    RingBuffer::initialize(memory.data(), 2, 64);
    static_cast<RingHeader*>(memory.data())->slot_count = 1;
    EXPECT_THROW(RingBuffer ring(memory.data()), TransportError);
}

TEST(RingBuffer, CorruptMessageSizeIsATransportError)
{
    SharedMapping memory(RingBuffer::bytesFor(2, 64));
    RingBuffer::initialize(memory.data(), 2, 64);
    RingBuffer ring(memory.data());
    ring.beginWrite(1s, {});
    ring.commitWrite(8);
    // What a broken producer could leave: a size beyond the slot.
    auto* slot = reinterpret_cast<SlotHeader*>(static_cast<std::byte*>(memory.data()) + sizeof(RingHeader));
    ASSERT_EQ(slot->bytes, 8u);
    slot->bytes = 65;
    EXPECT_THROW(ring.beginRead(1s, {}), TransportError);
}

// --- SharedBarrier ---------------------------------------------------------------------

struct BarrierBlock {
    SharedBarrier barrier;
    std::atomic<uint32_t> abort_flag;
    std::atomic<uint64_t> arrivals;
};

TEST(SharedBarrier, NobodyPassesARoundBeforeEveryoneArrived)
{
    constexpr uint32_t kProcesses = 4;
    constexpr uint64_t kRounds = 2000;
    SharedMapping memory(sizeof(BarrierBlock));
    auto* block = static_cast<BarrierBlock*>(memory.data());
    block->barrier.init(kProcesses);

    std::vector<std::unique_ptr<Child>> children;
    for (uint32_t p = 0; p < kProcesses; ++p) {
        children.push_back(std::make_unique<Child>([&] {
            WaitContext context{&block->abort_flag, {}};
            for (uint64_t round = 0; round < kRounds; ++round) {
                block->arrivals.fetch_add(1);
                if (block->barrier.wait(10s, context) != BarrierResult::Ok)
                    return childFailure(1, "wait failed in round " + std::to_string(round));
                // Everyone has arrived for this round; nobody can be past the next barrier.
                uint64_t seen = block->arrivals.load();
                if (seen < kProcesses * (round + 1) || seen >= kProcesses * (round + 2))
                    return childFailure(2, "round " + std::to_string(round) + " saw " + std::to_string(seen) +
                                               " arrivals");
            }
            return 0;
        }));
    }
    for (auto& child : children) EXPECT_EQ(child->wait(), 0);
    EXPECT_EQ(block->arrivals.load(), kProcesses * kRounds);
}

TEST(SharedBarrier, AMissingParticipantMakesTheOthersTimeOut)
{
    SharedMapping memory(sizeof(BarrierBlock));
    auto* block = static_cast<BarrierBlock*>(memory.data());
    block->barrier.init(3);
    WaitContext context{&block->abort_flag, {}};

    Child missing([] {
        pause();  // never arrives; killed below
        return 0;
    });
    Child other([&] {
        auto start = Clock::now();
        if (block->barrier.wait(500ms, context) != BarrierResult::TimedOut) return childFailure(1, "did not time out");
        if (millisSince(start) < 500 || millisSince(start) > 3500) return childFailure(2, "timed out off time");
        return 0;
    });
    missing.kill();
    EXPECT_EQ(missing.wait(), 128 + SIGKILL);
    auto start = Clock::now();
    EXPECT_EQ(block->barrier.wait(500ms, context), BarrierResult::TimedOut);
    EXPECT_GE(millisSince(start), 500);
    EXPECT_LT(millisSince(start), 3500);
    EXPECT_EQ(other.wait(), 0);
}

TEST(SharedBarrier, AbortWakesAWaiterPromptly)
{
    SharedMapping memory(sizeof(BarrierBlock));
    auto* block = static_cast<BarrierBlock*>(memory.data());
    block->barrier.init(2);
    Child aborter([&] {
        std::this_thread::sleep_for(100ms);
        block->abort_flag.store(1);
        block->barrier.wakeWaiters();
        return 0;
    });
    auto start = Clock::now();
    EXPECT_EQ(block->barrier.wait(20s, {&block->abort_flag, {}}), BarrierResult::Aborted);
    EXPECT_LT(millisSince(start), 5000);  // long before the 20 s timeout
    EXPECT_EQ(aborter.wait(), 0);
    // Aborted stays aborted.
    EXPECT_EQ(block->barrier.wait(20s, {&block->abort_flag, {}}), BarrierResult::Aborted);
}

TEST(SharedBarrier, AbortFlagAloneIsSeenWithinASlice)
{
    SharedMapping memory(sizeof(BarrierBlock));
    auto* block = static_cast<BarrierBlock*>(memory.data());
    block->barrier.init(2);
    Child aborter([&] {
        std::this_thread::sleep_for(100ms);
        block->abort_flag.store(1);  // no wake-up: the waiter's next slice sees it
        return 0;
    });
    auto start = Clock::now();
    EXPECT_EQ(block->barrier.wait(20s, {&block->abort_flag, {}}), BarrierResult::Aborted);
    EXPECT_LT(millisSince(start), 5000);
    EXPECT_EQ(aborter.wait(), 0);
}

TEST(SharedBarrier, AThrowingPollPropagates)
{
    SharedBarrier barrier;
    barrier.init(2);
    int polls = 0;
    WaitContext context{nullptr, [&] {
                            if (++polls == 2) throw std::runtime_error("worker 1 died");
                        }};
    EXPECT_EQ(errorOf([&] { barrier.wait(10s, context); }), "worker 1 died");
    EXPECT_EQ(polls, 2);
}

TEST(SharedBarrier, OneParticipantNeverWaits)
{
    SharedBarrier barrier;
    barrier.init(1);
    for (int i = 0; i < 3; ++i) EXPECT_EQ(barrier.wait(1ms, {}), BarrierResult::Ok);
}

// --- ShmTransport ----------------------------------------------------------------------

constexpr uint32_t kTileWidth = 48, kTileHeight = 32, kTiles = 3;
constexpr PixelRect kScreen{0, 0, kTileWidth * kTiles, kTileHeight};

PixelRect tileOf(uint32_t worker) { return {worker * kTileWidth, 0, kTileWidth, kTileHeight}; }

// What a worker "renders" at a pixel: different in every frame.
void patternAt(uint32_t x, uint32_t y, uint64_t frame, uint8_t* out)
{
    out[0] = uint8_t(x * 7 + frame);
    out[1] = uint8_t(y * 13 + frame * 3);
    out[2] = uint8_t((x ^ y) + frame * 5);
    out[3] = uint8_t(255 - frame);
}

ImageRgba8 render(const PixelRect& region, uint64_t frame)
{
    ImageRgba8 image(region.width, region.height);
    for (uint32_t y = 0; y < region.height; ++y)
        for (uint32_t x = 0; x < region.width; ++x) patternAt(region.x + x, region.y + y, frame, image.row(y) + x * 4);
    return image;
}

// Three disjoint regions tiling the screen, different every frame, the same in every
// process: a first cut along one axis, the rest cut along a random axis, shuffled.
// Cuts may fall on an edge, which leaves a worker an empty region.
std::vector<PixelRect> regionsOf(uint64_t frame)
{
    std::mt19937 rng(uint32_t(frame * 7919 + 1));
    auto cut = [&](uint32_t size) { return uint32_t(rng() % (size + 1)); };
    std::vector<PixelRect> regions;
    PixelRect rest = kScreen;
    if (rng() % 2) {
        uint32_t x = cut(rest.width);
        regions.push_back({0, 0, x, rest.height});
        rest = {x, 0, rest.width - x, rest.height};
    } else {
        uint32_t y = cut(rest.height);
        regions.push_back({0, 0, rest.width, y});
        rest = {0, y, rest.width, rest.height - y};
    }
    if (rng() % 2) {
        uint32_t w = cut(rest.width);
        regions.push_back({rest.x, rest.y, w, rest.height});
        regions.push_back({rest.x + w, rest.y, rest.width - w, rest.height});
    } else {
        uint32_t h = cut(rest.height);
        regions.push_back({rest.x, rest.y, rest.width, h});
        regions.push_back({rest.x, rest.y + h, rest.width, rest.height - h});
    }
    std::shuffle(regions.begin(), regions.end(), rng);
    return regions;
}

// A transport block in a named segment that the test's processes open by name.
struct TransportSegment {
    SegmentOwner owner;
    std::string name = uniqueSegmentName("transport-test");
    SharedSegment segment;

    explicit TransportSegment(std::chrono::milliseconds timeout)
        : segment(owner.create(name, ShmTransport::bytesFor(kTiles, kTileWidth, kTileHeight)))
    {
        ShmTransport::initialize(segment.data(), segment.size(), kTiles, kTileWidth, kTileHeight, timeout);
    }
};

// One worker's frames: render, send, render barrier, receive, check the tile.
int runWorker(const std::string& segment_name, uint32_t rank, uint64_t frames)
{
    SharedSegment segment = SharedSegment::open(segment_name, SharedSegment::Access::ReadWrite);
    ShmTransport transport(segment.data(), segment.size(), rank);
    PixelRect tile = tileOf(rank);
    for (uint64_t frame = 0; frame < frames; ++frame) {
        transport.barrier(SyncPoint::Camera);
        std::vector<PixelRect> regions = regionsOf(frame);
        PixelRect region = regions[rank];
        ImageRgba8 image = render(region, frame);
        ImageRgba8 assembled(kTileWidth, kTileHeight);  // all zero: a missing piece shows
        PixelRect own = intersect(region, tile);
        for (uint32_t y = 0; y < own.height; ++y)
            std::memcpy(assembled.row(own.y - tile.y + y) + (own.x - tile.x) * 4,
                        image.row(own.y - region.y + y) + (own.x - region.x) * 4, size_t(own.width) * 4);
        for (uint32_t j = 0; j < kTiles; ++j)
            if (j != rank) transport.sendPiece(j, frame, intersect(region, tileOf(j)), image, region);
        transport.barrier(SyncPoint::Render);
        for (uint32_t j = 0; j < kTiles; ++j) {
            if (j == rank) continue;
            PixelRect got = transport.receivePiece(j, frame, assembled, tile);
            if (got != intersect(regions[j], tile))
                return childFailure(1, "frame " + std::to_string(frame) + ": wrong rect from " + std::to_string(j));
        }
        ImageRgba8 expected = render(tile, frame);
        if (assembled.pixels != expected.pixels)
            return childFailure(2, "frame " + std::to_string(frame) + ": tile differs from the pattern");
        transport.barrier(SyncPoint::Display);
    }
    return 0;
}

TEST(ShmTransport, ThreeWorkersAssembleTheirTilesFromRandomRegions)
{
    constexpr uint64_t kFrames = 40;
    // The regions really vary: some frame gives some worker nothing, some piece is
    // neither empty nor a whole tile.
    bool some_empty = false, some_partial = false;
    for (uint64_t frame = 0; frame < kFrames; ++frame)
        for (const PixelRect& region : regionsOf(frame)) {
            some_empty |= region.empty();
            PixelRect piece = intersect(region, tileOf(0));
            some_partial |= !piece.empty() && piece != tileOf(0);
        }
    EXPECT_TRUE(some_empty);
    EXPECT_TRUE(some_partial);

    TransportSegment block(2s);
    std::vector<std::unique_ptr<Child>> workers;
    for (uint32_t rank = 0; rank < kTiles; ++rank)
        workers.push_back(std::make_unique<Child>([&, rank] { return runWorker(block.name, rank, kFrames); }));
    auto poll = [&] {
        for (uint32_t rank = 0; rank < kTiles; ++rank)
            if (std::optional<int> code = workers[rank]->poll(); code && *code != 0)
                throw std::runtime_error("worker " + std::to_string(rank) + " exited with " + std::to_string(*code));
    };
    ShmTransport coordinator(block.segment.data(), block.segment.size(), kTiles, poll);
    EXPECT_TRUE(coordinator.isCoordinator());
    EXPECT_EQ(coordinator.workerCount(), kTiles);
    try {
        for (uint64_t frame = 0; frame < kFrames; ++frame) {
            coordinator.barrier(SyncPoint::Camera);
            coordinator.barrier(SyncPoint::Display);
        }
    } catch (const std::exception& e) {
        ADD_FAILURE() << e.what();
        coordinator.abort();
    }
    for (auto& worker : workers) EXPECT_EQ(worker->wait(), 0);
}

void* initializedBlock(const SharedMapping& memory, uint32_t workers, std::chrono::milliseconds timeout)
{
    ShmTransport::initialize(memory.data(), memory.size(), workers, 16, 16, timeout);
    return memory.data();
}

// A block for two workers with pieces up to 16x16, and both workers' ends, in this process.
struct LocalPair {
    SharedMapping memory{ShmTransport::bytesFor(2, 16, 16)};
    ShmTransport zero, one;
    explicit LocalPair(std::chrono::milliseconds timeout = 200ms)
        : zero(initializedBlock(memory, 2, timeout), memory.size(), 0), one(memory.data(), memory.size(), 1)
    {
    }
};

TEST(ShmTransport, APieceOfAnotherFrameIsDetected)
{
    LocalPair pair;
    PixelRect rect{0, 0, 8, 8};
    ImageRgba8 image = render(rect, 5);
    pair.zero.sendPiece(1, 5, rect, image, rect);
    ImageRgba8 target(16, 16);
    try {
        pair.one.receivePiece(0, 4, target, {0, 0, 16, 16});
        ADD_FAILURE() << "no error";
    } catch (const SyncError& e) {
        ADD_FAILURE() << "a SyncError: " << e.what();
    } catch (const TransportError& e) {
        EXPECT_STREQ(e.what(), "worker 1: piece from worker 0: frame 5 arrived, expected frame 4");
    }
}

TEST(ShmTransport, PiecesLandWhereTheySayAndEmptyPiecesChangeNothing)
{
    LocalPair pair;
    PixelRect source_rect{10, 20, 16, 16};
    ImageRgba8 source = render(source_rect, 3);
    PixelRect piece{14, 25, 5, 3};  // inside the source, offset in both axes
    pair.zero.sendPiece(1, 3, piece, source, source_rect);
    pair.zero.sendPiece(1, 4, {7, 7, 0, 5}, source, source_rect);  // empty

    PixelRect target_rect{12, 24, 16, 16};
    ImageRgba8 target(16, 16);
    EXPECT_EQ(pair.one.receivePiece(0, 3, target, target_rect), piece);
    for (uint32_t y = 0; y < 16; ++y)
        for (uint32_t x = 0; x < 16; ++x) {
            uint32_t sx = target_rect.x + x, sy = target_rect.y + y;
            bool covered = intersect(piece, {sx, sy, 1, 1}) == PixelRect{sx, sy, 1, 1};
            uint8_t expected[4] = {0, 0, 0, 0};
            if (covered) patternAt(sx, sy, 3, expected);
            ASSERT_EQ(std::memcmp(target.row(y) + x * 4, expected, 4), 0) << x << "," << y;
        }
    ImageRgba8 before = target;
    EXPECT_TRUE(pair.one.receivePiece(0, 4, target, target_rect).empty());
    EXPECT_EQ(target.pixels, before.pixels);
}

TEST(ShmTransport, APieceOutsideTheTargetIsRejected)
{
    LocalPair pair;
    PixelRect rect{0, 0, 8, 8};
    ImageRgba8 image = render(rect, 0);
    pair.zero.sendPiece(1, 0, rect, image, rect);
    ImageRgba8 target(8, 8);
    std::string error = errorOf([&] { pair.one.receivePiece(0, 0, target, {4, 0, 8, 8}); });
    EXPECT_NE(error.find("outside the target"), std::string::npos) << error;
}

TEST(ShmTransport, CallerMistakesAreCaughtBeforeWriting)
{
    LocalPair pair;
    PixelRect rect{0, 0, 16, 16};
    ImageRgba8 image = render(rect, 0);
    EXPECT_THROW(pair.zero.sendPiece(0, 0, rect, image, rect), std::invalid_argument);           // to itself
    EXPECT_THROW(pair.zero.sendPiece(2, 0, rect, image, rect), std::invalid_argument);           // no such worker
    EXPECT_THROW(pair.zero.sendPiece(1, 0, {8, 8, 16, 16}, image, rect), std::invalid_argument);  // outside source
    ImageRgba8 big = render({0, 0, 17, 16}, 0);
    EXPECT_THROW(pair.zero.sendPiece(1, 0, {0, 0, 17, 16}, big, {0, 0, 17, 16}), std::invalid_argument);  // too big
}

TEST(ShmTransport, WaitsTimeOutAndAbortReachesEveryone)
{
    LocalPair pair(150ms);
    ImageRgba8 target(16, 16);
    auto start = Clock::now();
    std::string error = errorOf([&] { pair.one.receivePiece(0, 0, target, {0, 0, 16, 16}); });
    EXPECT_GE(millisSince(start), 150);
    EXPECT_EQ(error, "ring 0->1: timed out after 150 ms waiting for data (sender not writing)");

    pair.zero.abort();
    EXPECT_THROW(pair.one.barrier(SyncPoint::Render), SyncError);
    error = errorOf([&] { pair.one.barrier(SyncPoint::Camera); });
    EXPECT_EQ(error, "worker 1: aborted while waiting for the camera barrier");
    EXPECT_THROW(pair.one.receivePiece(0, 0, target, {0, 0, 16, 16}), SyncError);
}

TEST(ShmTransport, AttachingChecksTheBlock)
{
    size_t bytes = ShmTransport::bytesFor(2, 16, 16);
    SharedMapping memory(bytes);
    EXPECT_THROW(ShmTransport(memory.data(), bytes, 0), TransportError);  // never initialised
    ShmTransport::initialize(memory.data(), bytes, 2, 16, 16, 1s);
    EXPECT_NO_THROW(ShmTransport(memory.data(), bytes, 2));  // the coordinator
    EXPECT_THROW(ShmTransport(memory.data(), bytes, 3), TransportError);
    EXPECT_THROW(ShmTransport(memory.data(), bytes - 64, 0), TransportError);
    auto* header = static_cast<ShmTransportHeader*>(memory.data());
    header->version = kShmTransportVersion + 1;
    std::string error = errorOf([&] { ShmTransport(memory.data(), bytes, 0); });
    EXPECT_NE(error.find("protocol version"), std::string::npos) << error;
    header->version = kShmTransportVersion;
    header->max_piece_width = 17;  // sizes that disagree with the layout
    EXPECT_THROW(ShmTransport(memory.data(), bytes, 0), TransportError);
    header->max_piece_width = 16;
    EXPECT_NO_THROW(ShmTransport(memory.data(), bytes, 0));

    ShmTransport coordinator(memory.data(), bytes, 2);
    EXPECT_THROW(coordinator.barrier(SyncPoint::Render), std::invalid_argument);
    EXPECT_THROW(ShmTransport::initialize(memory.data(), bytes - 1, 2, 16, 16, 1s), std::invalid_argument);
}

// Workers 0 and 1 of three, with worker 2 killed after the camera barrier: `expect` is the
// start of the SyncError their render barrier must end with, within `limit`.
int survivor(const std::string& segment_name, uint32_t rank, const std::string& expect, std::chrono::milliseconds limit)
{
    SharedSegment segment = SharedSegment::open(segment_name, SharedSegment::Access::ReadWrite);
    ShmTransport transport(segment.data(), segment.size(), rank);
    transport.barrier(SyncPoint::Camera);
    PixelRect tile = tileOf(rank);
    ImageRgba8 image = render(tile, 0);
    for (uint32_t j = 0; j < kTiles; ++j)
        if (j != rank) transport.sendPiece(j, 0, {}, image, tile);
    auto start = Clock::now();
    try {
        transport.barrier(SyncPoint::Render);
    } catch (const SyncError& e) {
        std::string what = e.what();
        if (what.find(expect) == std::string::npos) return childFailure(1, "wrong error: " + what);
        if (millisSince(start) > limit.count()) return childFailure(2, "too late: " + what);
        return 0;
    }
    return childFailure(3, "render barrier passed without worker 2");
}

int doomed(const std::string& segment_name)
{
    SharedSegment segment = SharedSegment::open(segment_name, SharedSegment::Access::ReadWrite);
    ShmTransport transport(segment.data(), segment.size(), 2);
    transport.barrier(SyncPoint::Camera);
    std::this_thread::sleep_for(100ms);  // out of the camera barrier's way, then gone
    raise(SIGKILL);
    return 0;
}

TEST(ShmTransport, AKilledWorkerMakesTheOthersTimeOut)
{
    TransportSegment block(1s);
    // Timed out after the 1 s timeout, well before 1 s + slack.
    std::string expect = "timed out after 1000 ms waiting for the render barrier";
    Child zero([&] { return survivor(block.name, 0, expect, 4000ms); });
    Child one([&] { return survivor(block.name, 1, expect, 4000ms); });
    Child two([&] { return doomed(block.name); });
    ShmTransport coordinator(block.segment.data(), block.segment.size(), kTiles);
    coordinator.barrier(SyncPoint::Camera);
    EXPECT_EQ(two.wait(), 128 + SIGKILL);
    EXPECT_EQ(zero.wait(), 0);
    EXPECT_EQ(one.wait(), 0);
}

TEST(ShmTransport, TheCoordinatorNoticesADeadWorkerAndAbortsTheRest)
{
    // Timeouts far beyond the test: only the coordinator's abort can end the waits.
    TransportSegment block(60s);
    Child zero([&] { return survivor(block.name, 0, "aborted", 30000ms); });
    Child one([&] { return survivor(block.name, 1, "aborted", 30000ms); });
    Child two([&] { return doomed(block.name); });
    Child* workers[] = {&zero, &one, &two};
    auto poll = [&] {
        for (uint32_t rank = 0; rank < kTiles; ++rank)
            if (std::optional<int> code = workers[rank]->poll(); code && *code != 0)
                throw std::runtime_error("worker " + std::to_string(rank) + " died");
    };
    ShmTransport coordinator(block.segment.data(), block.segment.size(), kTiles, poll);
    auto start = Clock::now();
    coordinator.barrier(SyncPoint::Camera);
    EXPECT_EQ(errorOf([&] { coordinator.barrier(SyncPoint::Display); }), "worker 2 died");
    coordinator.abort();
    EXPECT_EQ(zero.wait(), 0);
    EXPECT_EQ(one.wait(), 0);
    EXPECT_LT(millisSince(start), 30000);
}

}  // namespace
}  // namespace tessera
