// Named shared-memory segments with real processes: creation, mapping, access, names and the
// removal of what a killed run left behind.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <regex>
#include <string>

#include <gtest/gtest.h>

#include "forked_child.h"
#include "transport/shared_segment.h"

namespace tessera {
namespace {

using namespace std::chrono_literals;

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

}  // namespace
}  // namespace tessera
