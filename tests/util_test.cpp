// The small helpers every command uses: frame lists, numbers for people, fixed-size names.
#include <gtest/gtest.h>

#include "util/error.h"
#include "util/frame_list.h"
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

}  // namespace
}  // namespace tessera
