// The small helpers every command uses: frame lists, numbers for people, fixed-size names.
#include <random>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <vector>

#include <gtest/gtest.h>

#include "util/image.h"
#include "util/error.h"
#include "util/frame_list.h"
#include "util/parse.h"
#include "util/mapped_file.h"
#include "util/process_memory.h"
#include "util/temp_directory.h"
#include "util/text.h"

namespace tessera {
namespace {

TEST(FrameList, NamesRangesStepsLastAllAndNone)
{
    FrameList list = FrameList::parse("3,10-12,100-200/25");
    for (uint64_t f : {3, 10, 11, 12, 100, 125, 150, 175, 200}) EXPECT_TRUE(list.contains(f, 1000)) << f;
    for (uint64_t f : {0, 4, 9, 13, 101, 124, 201, 225}) EXPECT_FALSE(list.contains(f, 1000)) << f;
    EXPECT_EQ(list.largestNamed(), 100u);
    EXPECT_FALSE(list.includesLast());
    FrameList last = FrameList::parse("last");
    EXPECT_TRUE(last.includesLast());
    EXPECT_TRUE(last.contains(9, 10));
    EXPECT_FALSE(last.contains(8, 10));
    EXPECT_TRUE(FrameList::parse("all").contains(12345, 20000));
    EXPECT_TRUE(FrameList::parse("none").empty());
    for (const char* bad : {"", "x", "1,,2", "5-3", "1-", "-4", "0-10/0", "0-10/x", "1.5", "2-4/-1"})
        EXPECT_THROW(FrameList::parse(bad), InputError) << bad;
}

TEST(Text, GroupedNumbersAndNamesThatDoNotFit)
{
    EXPECT_EQ(groupedNumber(0), "0");
    EXPECT_EQ(groupedNumber(999), "999");
    EXPECT_EQ(groupedNumber(1000), "1,000");
    EXPECT_EQ(groupedNumber(100001700), "100,001,700");
    char field[8];
    copyText(field, "a longer text than fits");
    EXPECT_STREQ(field, "a longe");
    EXPECT_THROW(copyName(field, "12345678", "name"), InputError);
    copyName(field, "1234567", "name");
    EXPECT_STREQ(field, "1234567");
}

// boxDownsample averages each block, firstSamples takes its top left pixel.
TEST(Image, DownsamplingAveragesOrPicksEachBlock)
{
    std::mt19937 rng(5);
    ImageRgba8 image(12, 6);
    for (uint8_t& v : image.pixels) v = uint8_t(rng());
    EXPECT_EQ(boxDownsample(image, 1).pixels, image.pixels);
    EXPECT_EQ(firstSamples(image, 1).pixels, image.pixels);
    for (uint32_t factor : {2u, 3u, 6u}) {
        ImageRgba8 small = boxDownsample(image, factor), first = firstSamples(image, factor);
        ASSERT_EQ(small.width, 12 / factor);
        ASSERT_EQ(small.height, 6 / factor);
        ASSERT_EQ(first.width, small.width);
        ASSERT_EQ(first.height, small.height);
        for (uint32_t y = 0; y < small.height; ++y)
            for (uint32_t x = 0; x < small.width; ++x)
                for (uint32_t c = 0; c < 4; ++c) {
                    ASSERT_EQ(first.row(y)[x * 4 + c], image.row(y * factor)[x * factor * 4 + c]) << factor << " " << x << "," << y;
                    uint32_t sum = 0;
                    for (uint32_t sy = 0; sy < factor; ++sy)
                        for (uint32_t sx = 0; sx < factor; ++sx) sum += image.row(y * factor + sy)[(x * factor + sx) * 4 + c];
                    double mean = double(sum) / double(factor * factor);
                    EXPECT_LE(std::abs(double(small.row(y)[x * 4 + c]) - mean), 0.5) << factor << " " << x << "," << y;
                }
    }
    // A one-pixel checkerboard of 0 and 255 seen at half the resolution: flat 128.
    ImageRgba8 checker(4, 4);
    for (uint32_t y = 0; y < 4; ++y)
        for (uint32_t x = 0; x < 4; ++x)
            for (uint32_t c = 0; c < 4; ++c) checker.row(y)[x * 4 + c] = (x + y) % 2 ? 255 : 0;
    for (uint8_t v : boxDownsample(checker, 2).pixels) EXPECT_EQ(v, 128);
}

TEST(Image, SsimIsOneForIdenticalImagesAndFallsWithNoise)
{
    ImageRgba8 image(64, 48);
    std::mt19937 rng(3);
    for (uint32_t y = 0; y < image.height; ++y)
        for (uint32_t x = 0; x < image.width; ++x)
            for (int c = 0; c < 3; ++c) image.row(y)[x * 4 + c] = uint8_t((x * 4 + y * 2 + c * 40) % 256);
    EXPECT_DOUBLE_EQ(ssim(image, image), 1.0);
    double previous = 1.0;
    for (int amplitude : {4, 16, 64}) {
        ImageRgba8 noisy = image;
        for (uint8_t& v : noisy.pixels) v = uint8_t(std::clamp(int(v) + int(rng() % (2 * amplitude + 1)) - amplitude, 0, 255));
        double s = ssim(noisy, image);
        EXPECT_LT(s, previous) << amplitude;
        EXPECT_NEAR(s, ssim(image, noisy), 1e-9);
        previous = s;
    }
    EXPECT_LT(previous, 0.9);
}

TEST(MappedFile, ShowsTheFileAndKeepsItAfterItsPagesAreLetGo)
{
    TempDirectory dir("mapped-file");
    std::vector<unsigned char> bytes(3 * 4096 + 123);
    std::mt19937 random(5);
    for (unsigned char& b : bytes) b = static_cast<unsigned char>(random());
    std::filesystem::path path = dir.path() / "data.bin";
    std::ofstream(path, std::ios::binary).write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
    std::string error;
    std::optional<MappedFile> file = MappedFile::open(path, error);
    ASSERT_TRUE(file) << error;
    ASSERT_EQ(file->size(), bytes.size());
    EXPECT_EQ(std::memcmp(file->bytes().data(), bytes.data(), bytes.size()), 0);
    // Pieces that start and end inside pages, run past the end or lie elsewhere, and the
    // whole: nothing is lost.
    std::span<const std::byte> all = std::as_bytes(file->bytes());
    file->release(all.subspan(100, 5000));
    file->release(std::span<const std::byte>(all.data() + all.size() - 10, 1000));
    file->release(std::as_bytes(std::span<const unsigned char>(bytes)));
    EXPECT_EQ(std::memcmp(file->bytes().data(), bytes.data(), bytes.size()), 0);
    file->release();
    EXPECT_EQ(std::memcmp(file->bytes().data(), bytes.data(), bytes.size()), 0);
    // Moved, the mapping stays where it was.
    const unsigned char* at = file->bytes().data();
    MappedFile moved = std::move(*file);
    EXPECT_EQ(moved.bytes().data(), at);
    EXPECT_EQ(file->size(), 0u);

    std::ofstream(dir.path() / "empty.bin");
    std::optional<MappedFile> empty = MappedFile::open(dir.path() / "empty.bin", error);
    ASSERT_TRUE(empty) << error;
    EXPECT_TRUE(empty->bytes().empty());
    EXPECT_FALSE(MappedFile::open(dir.path() / "none.bin", error));
    EXPECT_FALSE(error.empty());
    EXPECT_FALSE(MappedFile::open(dir.path(), error));
    EXPECT_EQ(error, "is a directory");
}

TEST(ProcessMemory, CountsMemoryTouched)
{
    ProcessMemory before = processMemory();
    ASSERT_GT(before.resident_bytes, 0u);
    EXPECT_GE(before.peak_resident_bytes, before.resident_bytes);
    constexpr size_t kBytes = size_t{64} << 20;
    std::vector<unsigned char> block(kBytes, 1);  // every page written
    ProcessMemory after = processMemory();
    EXPECT_GE(after.resident_bytes + (4u << 20), before.resident_bytes + kBytes);
    EXPECT_GE(after.peak_resident_bytes, after.resident_bytes);
    EXPECT_GE(after.anonymous_bytes + (4u << 20), kBytes);
    EXPECT_EQ(block[kBytes - 1], 1);
    EXPECT_NE(describeMemory(after).find("GiB (peak "), std::string::npos);
}

TEST(Parse, TriangleBudgetTextIsParsedOrRejected)
{
    EXPECT_EQ(parseTriangleBudget("full", "--budget"), UINT64_MAX);
    EXPECT_EQ(parseTriangleBudget("2M", "--budget"), 2'000'000u);
    EXPECT_EQ(parseTriangleBudget("750000", "--budget"), 750'000u);
    for (const char* bad : {"", "0", "-5", "lots", "2X", "1e99"}) EXPECT_THROW(parseTriangleBudget(bad, "--budget"), InputError) << bad;
}

}  // namespace
}  // namespace tessera
