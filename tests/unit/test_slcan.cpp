// SLCAN's classic data frame (firmware/proto/slcan.c), as Lawicel's protocol spells it: the line each end of
// the processor-in-the-loop link writes and reads.
#include <gtest/gtest.h>

#include <cstring>
#include <string>

#include "slcan.h"

namespace {

std::string line_of(const hal_can_frame_t &f)
{
    char out[SLCAN_LINE_MAX];
    return std::string(out, slcan_format(&f, out));
}

bool parses(const std::string &line, hal_can_frame_t &f) { return slcan_parse(line.data(), (uint32_t)line.size(), &f); }

}  // namespace

TEST(Slcan, FormatsAFrameAsTheProtocolSpellsIt)
{
    EXPECT_EQ(line_of({0x123, 2, {0xAB, 0x01}}), "t1232AB01\r");
    EXPECT_EQ(line_of({0x7FF, 0, {}}), "t7FF0\r");
    // the longest line: 't', 3 digits, the length, 16 digits, '\r'
    const std::string longest = line_of({0x080, 8, {1, 2, 3, 4, 5, 6, 7, 0xFF}});
    EXPECT_EQ(longest, "t080801020304050607FF\r");
    EXPECT_EQ(longest.size(), SLCAN_LINE_MAX);
    // a length past classic CAN's 8 goes as 8, an identifier past 11 bits as its low 11
    EXPECT_EQ(line_of({0x010, 12, {9, 9, 9, 9, 9, 9, 9, 9}}).size(), SLCAN_LINE_MAX);
    EXPECT_EQ(line_of({0x923, 0, {}}), "t1230\r");
}

TEST(Slcan, EveryIdentifierAndLengthComesBackAsSent)
{
    for (uint32_t id = 0; id <= 0x7FF; ++id) {
        const uint8_t dlc = (uint8_t)(id % 9);
        hal_can_frame_t f{id, dlc, {}};
        for (int k = 0; k < dlc; ++k) {
            f.data[k] = (uint8_t)(id * 7 + (uint32_t)k * 31);
        }
        std::string line = line_of(f);
        line.pop_back();  // the '\r' ends the line before it is parsed
        hal_can_frame_t g{};
        ASSERT_TRUE(parses(line, g)) << line;
        EXPECT_EQ(g.id, id);
        ASSERT_EQ(g.dlc, dlc);
        EXPECT_EQ(std::memcmp(g.data, f.data, dlc), 0) << line;
    }
}

TEST(Slcan, HexDigitsOfEitherCaseAndNothingElse)
{
    EXPECT_EQ(slcan_hexval('0'), 0);
    EXPECT_EQ(slcan_hexval('9'), 9);
    EXPECT_EQ(slcan_hexval('a'), 10);
    EXPECT_EQ(slcan_hexval('F'), 15);
    for (char c : {'g', 'G', '/', ':', '@', '`', ' ', '\r'}) {
        EXPECT_EQ(slcan_hexval(c), -1) << c;
    }
}

TEST(Slcan, LowerCaseDigitsAreRead)
{
    hal_can_frame_t f{};
    ASSERT_TRUE(parses("t7e03abcdef", f));
    EXPECT_EQ(f.id, 0x7E0u);
    EXPECT_EQ(f.dlc, 3);
    EXPECT_EQ(f.data[0], 0xAB);
    EXPECT_EQ(f.data[2], 0xEF);
}

TEST(Slcan, LinesThatAreNotAClassicFrameAreRefusedAndTheFrameLeftAlone)
{
    const hal_can_frame_t before{0x42, 1, {0x55}};
    for (const char *bad : {"", "t12", "t123", "T1234567890", "t8000", "t1239", "t1232AB", "t1232AB0102",
                            "t12G1AA", "t1231ZZ", "r1230", "O", "V"}) {
        hal_can_frame_t f = before;
        EXPECT_FALSE(parses(bad, f)) << bad;
        EXPECT_EQ(f.id, before.id) << bad;
        EXPECT_EQ(f.data[0], before.data[0]) << bad;
    }
}
