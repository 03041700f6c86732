// The bootloader's code, unchanged, on the STM32G474's flash as silicon behaves (firmware/ports/sim:
// datasheet timings on a simulated clock, power cuts inside an erase or a programming, torn double words
// failing their ECC, the independent watchdog on the LSI) and the board's CAN bit timing from the register
// values it writes. The figures are the datasheet's (firmware/ports/cortexm/g474_silicon.h), the
// bounds ISO 14229's (P2, P2*) and Bosch's CAN bit-timing conditions.
#include "boot_tester.hpp"

#include <algorithm>
#include <utility>

extern "C" {
#include "g474_silicon.h"
#include "sim_flash.h"
}

namespace {

// the size of the fixed-point node's image (./tandem build --target g474 --numeric fixed: 90 920 bytes, 45 pages)
constexpr uint32_t kFixedImage = 90920;

struct Silicon {
    std::vector<uint8_t> mem = std::vector<uint8_t>(BOOT_G474_SIZE, 0xFF);
    std::vector<uint8_t> cell = std::vector<uint8_t>(BOOT_G474_SIZE / 8, SIM_DW_ERASED);
    sim_flash_t s{};
    Tester t;
    // each frame the bootloader sent, with the instant on the flash's clock
    std::vector<std::pair<uint64_t, std::vector<uint8_t>>> sent;
    std::vector<std::pair<uint64_t, uint64_t>> ops;

    explicit Silicon(sim_flash_times_t times = sim_flash_typical())
    {
        sim_flash_init(&s, mem.data(), cell.data(), BOOT_G474_BASE, BOOT_G474_SIZE, BOOT_G474_SECTOR, times, false);
        sim_flash_bind(&s, &t.fl);
        s.op_user = this;
        reset();
    }
    static void on_sent(void *ctx, const hal_can_frame_t *f)
    {
        auto *me = static_cast<Silicon *>(ctx);
        if (me->s.off) return;  // the power went: a board says nothing more
        me->t.out.emplace_back(f->data, f->data + f->dlc);
        me->sent.emplace_back(me->s.now_ns, me->t.out.back());
    }
    // a reset: the server starts again (nothing it held survives), the flash stays as it is
    void reset()
    {
        boot_init(&t.b, &t.fl, on_sent, this, false);
    }
    // the boot decision and then a whole flash of img: the answer to the CRC check, as a byte (0: committed)
    int flash_all(const std::vector<uint8_t> &img, uint32_t crc = 0)
    {
        crc = crc ? crc : crc_of(img);
        if (t.req({0x10, 0x02}) != kProgramming) return -1;
        const auto e = t.erase(BOOT_G474_APP_START, (uint32_t)img.size());
        if (e != std::vector<uint8_t>{0x71, 0x01, 0xFF, 0x00, 0x00}) return -2;
        const auto dl = t.download(BOOT_G474_APP_START, (uint32_t)img.size());
        if (dl.size() != 4 || dl[0] != 0x74) return -3;
        const size_t block = ((size_t)dl[2] << 8 | dl[3]) - 2;
        uint8_t seq = 1;
        for (size_t at = 0; at < img.size(); at += block, ++seq) {
            if (t.block(seq, img.data() + at, std::min(block, img.size() - at)) != std::vector<uint8_t>{0x76, seq})
                return -4;
            sim_flash_kick(&s);  // the bootloader's main loop kicks after every frame (boot_g474.c)
        }
        if (t.req({0x37}) != std::vector<uint8_t>{0x77}) return -5;
        const auto c = t.check(crc);
        return c.size() == 5 && c[0] == 0x71 ? c[4] : -6;
    }
};

void record_op(void *user, uint64_t start, uint64_t end)
{
    static_cast<Silicon *>(user)->ops.emplace_back(start, end);
}

}  // namespace

TEST(BootSilicon, ProgrammingADoubleWordTwiceFailsAsTheG4sProgerrAndAnAllZeroWriteDoesNot)
{
    Silicon h;
    const uint8_t a[8] = {1, 2, 3, 4, 5, 6, 7, 8}, z[8] = {};
    ASSERT_EQ(h.t.fl.program(h.t.fl.ctx, BOOT_G474_APP_START, a, 8), 0);
    EXPECT_EQ(h.t.fl.program(h.t.fl.ctx, BOOT_G474_APP_START, a, 8), -1);  // not erased: PROGERR
    EXPECT_EQ(h.s.prog_errors, 1u);
    EXPECT_EQ(h.t.fl.program(h.t.fl.ctx, BOOT_G474_APP_START, z, 8), 0);  // the one write RM0440 allows
    // a double word's programming takes its datasheet time on the clock
    EXPECT_EQ(h.s.now_ns, 2u * G474_PROGRAM_DW_NS_TYP);
}

TEST(BootSilicon, ATornDescriptorReadsAsNoImageAndIsWipedByTheNextErase)
{
    Silicon h;
    const auto img = image(4096);
    ASSERT_EQ(h.flash_all(img), 0);
    boot_desc_t d;
    ASSERT_EQ(boot_app_check(&h.t.fl, &d), BOOT_APP_VALID);
    // the power goes 50 us into the descriptor page's erase (the first step of the next flash): its first
    // double word, the descriptor's, torn
    h.reset();
    ASSERT_EQ(h.t.req({0x10, 0x02}), kProgramming);
    h.s.cut_at_ns = h.s.now_ns + 50000u;
    EXPECT_NE(h.t.erase(BOOT_G474_APP_START, 4096), (std::vector<uint8_t>{0x71, 0x01, 0xFF, 0x00, 0x00}));
    sim_flash_power_up(&h.s);
    const uint32_t torn = (uint32_t)std::count(h.cell.begin(), h.cell.end(), (uint8_t)SIM_DW_TORN);
    EXPECT_EQ(torn, 1u);
    // read at power-up: an ECC error (on the board the NMI handler makes it a failed read), not a hang
    EXPECT_EQ(boot_app_check(&h.t.fl, &d), BOOT_APP_NO_DESCRIPTOR);
    EXPECT_GE(h.s.ecc_errors, 1u);
    h.reset();
    ASSERT_EQ(h.flash_all(img), 0);
    EXPECT_EQ(boot_app_check(&h.t.fl, &d), BOOT_APP_VALID);
    EXPECT_EQ(std::count(h.cell.begin(), h.cell.end(), (uint8_t)SIM_DW_TORN), 0);
}

TEST(BootSilicon, APowerCutAtEveryInstantOfAFixedPointImagesFlashLeavesABoardThatTakesAFullFlashAfter)
{
    // an old image on the board, then the fixed-point node's image flashed over it with the power cut
    // inside every erase and every programming (the descriptor's included) and between each two
    const auto old_img = image(12000), img = [] {
        auto v = image(kFixedImage);
        std::reverse(v.begin() + 80, v.end());  // another body behind the same vector table and header
        return v;
    }();
    Silicon h;
    ASSERT_EQ(h.flash_all(old_img), 0);
    const auto mem0 = h.mem, cell0 = h.cell;
    const uint64_t t0 = h.s.now_ns;
    h.reset();
    h.s.on_op = record_op;
    ASSERT_EQ(h.flash_all(img), 0);
    h.s.on_op = nullptr;
    const auto ops = h.ops;
    // the descriptor's page, 45 image pages, 11 365 double words, the descriptor's 3
    ASSERT_EQ(ops.size(), 1u + 45u + kFixedImage / 8u + 3u);
    // the instants to cut: inside each operation (a third of the way in), and as each ends (between it and
    // the next, where a request's frames or the CRC's reading come)
    std::vector<uint64_t> cuts;
    for (const auto &[start, end] : ops) cuts.push_back(start + (end - start) / 3 + 1);
    const size_t inside = cuts.size();
    for (const auto &[start, end] : ops) cuts.push_back(end);  // between each two, and after the last
    const uint32_t crc_old = crc_of(old_img), crc_new = crc_of(img);
    size_t trials = 0, came_back_old = 0, came_back_new = 0;
    for (size_t i = 0; i < cuts.size(); ++i) {
        const uint64_t cut = cuts[i];
        std::copy(mem0.begin(), mem0.end(), h.mem.begin());
        std::copy(cell0.begin(), cell0.end(), h.cell.begin());
        h.s.now_ns = t0;
        sim_flash_power_up(&h.s);
        h.s.cut_at_ns = cut;
        h.reset();
        const int got = h.flash_all(img, crc_new);
        ASSERT_TRUE(got != 0 || i == cuts.size() - 1) << "cut " << i;  // the cut stops it somewhere
        sim_flash_power_up(&h.s);
        boot_desc_t d;
        const boot_app_state_t st = boot_app_check(&h.t.fl, &d);
        // either no image, or a descriptor that does not check (the bootloader stays: it answers UDS), or
        // a whole image, the old or the new; never a hang, never a torn image started
        if (st == BOOT_APP_VALID) {
            ASSERT_TRUE(d.crc == crc_old || d.crc == crc_new) << "cut " << i;
            (d.crc == crc_new ? came_back_new : came_back_old)++;
        } else {
            ASSERT_TRUE(st == BOOT_APP_NO_DESCRIPTOR || st == BOOT_APP_BAD_DESCRIPTOR)
                << "cut " << i << ": " << boot_app_state_text(st);
        }
        h.reset();
        ASSERT_EQ(h.flash_all(img, crc_new), 0) << "cut " << i << (i < inside ? " inside" : " after") << " op "
                                                << i % inside;
        ASSERT_EQ(boot_app_check(&h.t.fl, &d), BOOT_APP_VALID) << "cut " << i;
        ASSERT_EQ(d.crc, crc_new);
        ++trials;
    }
    EXPECT_EQ(trials, 2 * ops.size());
    EXPECT_EQ(came_back_old, 0u);  // a cut inside the descriptor's erase tears it: the old image is gone
    EXPECT_EQ(came_back_new, 1u);  // a cut after the commit's last double word was programmed
}

TEST(BootSilicon, TheWatchdogNeverFiresInAFullFlashOfTheLargestImageAtTheFastLsiAndSlowestFlash)
{
    // the largest image the layout allows, every page at 24.47 ms, the watchdog at 34 kHz (470 ms)
    const auto img = image(BOOT_G474_APP_SIZE);
    Silicon h(sim_flash_slowest());
    const uint32_t reload = G474_BOOT_WATCHDOG_MS * G474_LSI_HZ_NOMINAL / G474_IWDG_PRESCALER / 1000u;
    sim_flash_watchdog(&h.s, reload, G474_IWDG_PRESCALER, G474_LSI_HZ_MAX);
    EXPECT_LT(h.s.wdg_timeout_ns, 471000000u);
    EXPECT_EQ(h.flash_all(img), 0);
    EXPECT_FALSE(h.s.wdg_fired);
    boot_desc_t d;
    EXPECT_EQ(boot_app_check(&h.t.fl, &d), BOOT_APP_VALID);  // and the check at reset (0.6 s at 16 MHz)
    EXPECT_FALSE(h.s.wdg_fired);
    // before the fix nothing kicked between the pages (the CPU stalls through each): it fires in the erase,
    // 19 pages in, and the board resets with its descriptor gone
    Silicon before(sim_flash_slowest());
    before.t.fl.kick = nullptr;
    sim_flash_watchdog(&before.s, reload, G474_IWDG_PRESCALER, G474_LSI_HZ_MAX);
    EXPECT_EQ(before.flash_all(img), -2);
    EXPECT_TRUE(before.s.wdg_fired);
    EXPECT_EQ(before.s.erases, 20u);  // 19 whole pages (the descriptor's first) and the one it cut
}

TEST(BootSilicon, EveryAnswerComesWithinP2OrAfterAPendingAndEachPendingWithinP2Star)
{
    // ISO 14229-2: the server answers within P2server (50 ms, as it advertises) or says "pending" (7F xx
    // 78) and then answers, or says it again, within P2*server (5 s); at the flash's slowest, the largest image
    const auto img = image(BOOT_G474_APP_SIZE);
    Silicon h(sim_flash_slowest());
    ASSERT_EQ(h.flash_all(img), 0);
    // the flash's clock stands still while frames come and go, so a request arrives at the instant of the
    // frame sent before it (its flow control, or the last answer to the request before): each frame is
    // timed from the one before, with P2 after a final answer or a flow control, P2* after a pending
    uint64_t since = 0, limit = 50000000u, worst_p2 = 0, worst_p2star = 0;
    size_t pendings = 0, erase_pendings = 0;
    for (const auto &[at, f] : h.sent) {
        const uint64_t gap = at - since;
        EXPECT_LE(gap, limit) << "a frame " << gap / 1e6 << " ms after the one before";
        uint64_t &worst = limit == 50000000u ? worst_p2 : worst_p2star;
        worst = std::max(worst, gap);
        const bool pending = f[0] == 3 && f[1] == 0x7F && f[3] == 0x78;
        since = at;
        limit = pending ? 5000000000u : 50000000u;
        pendings += pending;
        erase_pendings += pending && f[2] == 0x31;
    }
    EXPECT_GT(worst_p2star, 1000000000u);  // the erase's pendings: 64 pages, 1.57 s apart
    // 239 image pages and the descriptor: a pending before each 64 erased, one before the CRC check
    EXPECT_EQ(erase_pendings, (1u + 239u + 63u) / 64u + 1u);
    EXPECT_GT(pendings, erase_pendings);  // and before each block of more than 2 KiB
    EXPECT_LT(worst_p2star, 2000000000u);
    EXPECT_LT(worst_p2, 50000000u);
}

TEST(BootSilicon, FdcanBitTimingFromItsRegisterValueToleratesTheCrystalWithMarginAndNotHsi16)
{
    // the NBTP value g474_board.c writes, decoded as RM0440 defines its fields (each one less than its value)
    const uint32_t nbtp = G474_FDCAN_NBTP;
    const uint32_t sjw = ((nbtp >> 25) & 0x7F) + 1, brp = ((nbtp >> 16) & 0x1FF) + 1, tseg1 = ((nbtp >> 8) & 0xFF) + 1,
                   tseg2 = (nbtp & 0x7F) + 1;
    const uint32_t nbt = 1 + tseg1 + tseg2;
    // the kernel clock: PCLK1 = SYSCLK from the PLL on the crystal, 24 MHz / M * N / 2
    const double vco_in = G474_HSE_HZ / (double)G474_PLL_M, vco = vco_in * G474_PLL_N, sysclk = vco / 2;
    EXPECT_GE(vco_in, 2.66e6);  // the PLL's input range (datasheet: 2.66 to 16 MHz)
    EXPECT_LE(vco_in, 16e6);
    EXPECT_GE(vco, 96e6);  // and its VCO's (96 to 344 MHz)
    EXPECT_LE(vco, 344e6);
    EXPECT_DOUBLE_EQ(sysclk, 170e6);
    EXPECT_DOUBLE_EQ(sysclk / brp / nbt, 1e6);  // 1 Mbit/s
    const double sample = (1.0 + tseg1) / nbt;
    EXPECT_GT(sample, 0.75);  // CiA 601's 75-87.5 % at 1 Mbit/s
    EXPECT_LT(sample, 0.875);
    // Bosch's two conditions on the oscillator tolerance df (the prop segment is inside tseg1 here, so
    // phase segment 1 is at least phase segment 2: min(PS1, PS2) = PS2)
    const double ps = std::min(tseg2, tseg1), df1 = ps / (2.0 * (13.0 * nbt - tseg2)), df2 = sjw / (20.0 * nbt);
    const double df = std::min(df1, df2);
    EXPECT_NEAR(df, 3.0 / 436.0, 1e-12);  // 0.69 %
    EXPECT_GT(df, 10.0 * G474_HSE_PPM * 1e-6);  // a crystal's 100 ppm, ten times over
    // the review's finding, kept: HSI16's 1 % is more than this timing takes (why the clock is the crystal)
    EXPECT_LT(df, G474_HSI16_PPM * 1e-6);
}
