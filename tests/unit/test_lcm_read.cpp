// host/lcm_read on damaged LCM logs: a small log built here by the format's
// rules (a test double for a run's log, whose bytes the damage below walks
// through), then cut at every length and hit with random byte changes. Every
// event it returns lies inside the file, damage has an offset inside it, and
// nothing crashes (the ASan/UBSan pass of ./tandem test runs this too).
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include <unistd.h>

#include "lcm_read.hpp"

namespace {

void be(std::vector<uint8_t> &b, uint64_t v, int bytes)
{
    for (int k = bytes - 1; k >= 0; --k) {
        b.push_back((uint8_t)(v >> (8 * k)));
    }
}

std::vector<uint8_t> log_of(int events)
{
    std::vector<uint8_t> b;
    for (int n = 0; n < events; ++n) {
        const std::string ch = n % 3 ? "TANDEM_CAN" : "TANDEM_TRUTH";
        const uint32_t len = 10 + (uint32_t)(n * 7 % 40);
        be(b, 0xEDA1DA01u, 4);
        be(b, (uint64_t)n, 8);
        be(b, 1000u * (uint64_t)n, 8);
        be(b, ch.size(), 4);
        be(b, len, 4);
        b.insert(b.end(), ch.begin(), ch.end());
        for (uint32_t k = 0; k < len; ++k) {
            b.push_back((uint8_t)(n + k));
        }
    }
    return b;
}

struct Read {
    int events = 0;
    std::vector<tandem::LcmDamage> damage;
};

Read read(const std::vector<uint8_t> &bytes)
{
    // a file of this test's own: CTest runs the cases as parallel processes
    const std::string path = ::testing::TempDir() + "lcm_read_" +
                             ::testing::UnitTest::GetInstance()->current_test_info()->name() + "_" +
                             std::to_string(::getpid()) + ".lcm";
    std::ofstream(path, std::ios::binary).write((const char *)bytes.data(), (std::streamsize)bytes.size());
    tandem::LcmLogReader r(path);
    Read out;
    for (tandem::LcmEvent e; r.next(e);) {
        ++out.events;
        const uint8_t *end = e.data + e.size;
        EXPECT_LE(e.offset + 28 + e.channel.size() + e.size, bytes.size());
        EXPECT_LE(e.channel.size(), 256u);
        (void)end;
    }
    out.damage = r.damage();
    for (const auto &d : out.damage) {
        EXPECT_LT(d.offset, bytes.size());
    }
    std::remove(path.c_str());
    return out;
}

}  // namespace

TEST(LcmRead, AWholeLogReadsEveryEventAndNoDamage)
{
    const Read r = read(log_of(30));
    EXPECT_EQ(r.events, 30);
    EXPECT_TRUE(r.damage.empty());
}

TEST(LcmRead, ALogCutAtAnyLengthGivesTheEventsBeforeTheCutAndNamesIt)
{
    const auto whole = log_of(12);
    std::vector<size_t> ends;  // where each event ends
    for (size_t at = 0; at < whole.size();) {
        const uint32_t clen = (uint32_t)whole[at + 23] | (uint32_t)whole[at + 22] << 8;
        const uint32_t dlen = (uint32_t)whole[at + 27] | (uint32_t)whole[at + 26] << 8;
        at += 28 + clen + dlen;
        ends.push_back(at);
    }
    for (size_t n = 0; n <= whole.size(); ++n) {
        const Read r = read(std::vector<uint8_t>(whole.begin(), whole.begin() + (long)n));
        int complete = 0;
        while (complete < (int)ends.size() && ends[(size_t)complete] <= n) {
            ++complete;
        }
        ASSERT_EQ(r.events, complete) << "cut at " << n;
        const bool at_boundary = n == 0 || (complete > 0 && ends[(size_t)complete - 1] == n);
        ASSERT_EQ(r.damage.empty(), at_boundary) << "cut at " << n;
    }
}

TEST(LcmRead, RandomDamageNeverReadsOutsideTheFile)
{
    std::mt19937 rng(11);
    const auto whole = log_of(20);
    for (int trial = 0; trial < 1500; ++trial) {
        auto b = whole;
        const int hits = 1 + (int)(rng() % 6);
        for (int h = 0; h < hits; ++h) {
            const size_t at = rng() % b.size();
            b[at] = (uint8_t)(rng() % 3 == 0 ? 0xFF : rng());
        }
        const Read r = read(b);
        ASSERT_LE(r.events, 20);
    }
}
