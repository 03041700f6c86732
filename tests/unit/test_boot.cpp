// The bootloader's UDS server (firmware/boot) on an in-memory NOR flash with
// the STM32G474's geometry: what ISO 14229 and the design say it must do.
// The flash here is a test double (a byte array with NOR rules: erase to
// 0xFF by sector, programming only clears bits); the flash as the G474's silicon
// fails (timings, tears, ECC, the watchdog) is test_boot_silicon.cpp's, and the
// host bootloader on it with the real bus tests/py/test_flash*.py's.
#include "boot_tester.hpp"

TEST(Boot, Crc32IsIeee8023AsZlibComputesIt)
{
    const uint8_t s[] = "123456789";
    EXPECT_EQ(boot_crc32(0, s, 9), 0xCBF43926u);  // the standard check value
    EXPECT_EQ(boot_crc32(boot_crc32(0, s, 4), s + 4, 5), 0xCBF43926u);
}

TEST(Boot, AGoodDownloadWithTheRightCrcBecomesBootableAndNothingElseDoes)
{
    Tester t;
    const auto img = image(10000);
    boot_desc_t d;
    EXPECT_EQ(boot_app_check(&t.fl, &d), BOOT_APP_NO_DESCRIPTOR);
    flash(t, img);
    EXPECT_EQ(boot_app_check(&t.fl, &d), BOOT_APP_NO_DESCRIPTOR);  // not before the check routine
    EXPECT_EQ(t.check(crc_of(img) ^ 1u), (std::vector<uint8_t>{0x71, 0x01, 0x02, 0x02, 0x01}));
    EXPECT_EQ(boot_app_check(&t.fl, &d), BOOT_APP_NO_DESCRIPTOR);  // a wrong CRC commits nothing
    EXPECT_EQ(t.check(crc_of(img)), (std::vector<uint8_t>{0x71, 0x01, 0x02, 0x02, 0x00}));
    ASSERT_EQ(boot_app_check(&t.fl, &d), BOOT_APP_VALID);
    EXPECT_EQ(d.size, img.size());
    EXPECT_EQ(std::memcmp(t.nor.at(BOOT_G474_APP_START), img.data(), img.size()), 0);
    // a bit of the image lost afterwards (a flash cell): it no longer boots
    ASSERT_EQ(img[1234], 0xC2);
    t.nor.at(BOOT_G474_APP_START)[1234] = 0x42;
    EXPECT_EQ(boot_app_check(&t.fl, &d), BOOT_APP_CRC_MISMATCH);
}

TEST(Boot, AnImageWithoutAVectorTableForThisBoardIsRefusedThoughItsCrcMatches)
{
    // random bytes, an image of a few bytes, a stack outside RAM, a reset vector outside the image or not
    // Thumb, a handler pointing elsewhere: each arrives whole (its CRC matches) and none is committed
    const auto good = image(4096);
    auto set = [](std::vector<uint8_t> v, int word, uint32_t x) {
        for (int b = 0; b < 4; ++b) v[4 * word + b] = (uint8_t)(x >> (8 * b));
        return v;
    };
    std::vector<uint8_t> noise(4096);
    for (size_t i = 0; i < noise.size(); ++i) noise[i] = (uint8_t)i;  // SP 0x03020100
    const std::vector<std::vector<uint8_t>> bad = {
        noise,
        std::vector<uint8_t>(good.begin(), good.begin() + 8),
        set(good, 0, 0x10000000u),                                   // the stack outside RAM
        set(good, 0, BOOT_G474_RAM_BASE + BOOT_G474_RAM_SIZE + 4),   // past its top
        set(good, 1, BOOT_G474_APP_START + 0x100u),                  // the reset vector not Thumb
        set(good, 1, BOOT_G474_APP_START + 4096u + 1u),              // past the image
        set(good, 5, 0x00001235u),                                   // a handler outside the image
        std::vector<uint8_t>(4096, 0xFF),
    };
    for (const auto &img : bad) {
        Tester t;
        flash(t, img);
        EXPECT_EQ(t.check(crc_of(img)), (std::vector<uint8_t>{0x7F, 0x31, 0x31})) << img.size();
        boot_desc_t d;
        EXPECT_EQ(boot_app_check(&t.fl, &d), BOOT_APP_NO_DESCRIPTOR);
    }
    Tester t;
    flash(t, good);
    EXPECT_EQ(t.check(crc_of(good)), (std::vector<uint8_t>{0x71, 0x01, 0x02, 0x02, 0x00}));
    boot_desc_t d;
    EXPECT_EQ(boot_app_check(&t.fl, &d), BOOT_APP_VALID);
}

TEST(Boot, AnImageWhoseHeaderNamesAnotherBoardOrAddressIsRefusedThoughItsCrcMatches)
{
    // the header (firmware/boot/image_header.h) at offset 0x40, pointed at by vector 7: each image below has a
    // good vector table and arrives whole, but is for another board, linked elsewhere, or has no header
    const auto good = image(4096);
    auto set = [](std::vector<uint8_t> v, int word, uint32_t x) {
        for (int b = 0; b < 4; ++b) v[4 * word + b] = (uint8_t)(x >> (8 * b));
        return v;
    };
    const std::vector<std::vector<uint8_t>> bad = {
        set(good, 17, 0x36383341u),                         // "A386": the emulated board's image
        set(good, 17, 0x2B50304Du),                         // "M0P+"
        set(good, 18, BOOT_G474_BASE),                      // linked for 0x08000000 (no bootloader)
        set(good, 16, 0x4D444E55u),                         // no "TNDM"
        set(good, 19, 2),                                   // a header version this bootloader does not know
        set(good, 7, 0),                                    // no header
        set(good, 7, BOOT_G474_APP_START + 0x42u),          // not word-aligned
        set(good, 7, BOOT_G474_APP_START + 4096u - 8u),     // running past the image's end
        set(good, 7, BOOT_G474_BASE + 0x40u),               // outside the image
    };
    for (const auto &img : bad) {
        Tester t;
        flash(t, img);
        EXPECT_EQ(t.check(crc_of(img)), (std::vector<uint8_t>{0x7F, 0x31, 0x31}));
        boot_desc_t d;
        EXPECT_EQ(boot_app_check(&t.fl, &d), BOOT_APP_NO_DESCRIPTOR);
    }
}

TEST(Boot, EraseClearsTheDescriptorBeforeAnySectorOfTheImage)
{
    Tester t;
    const auto img = image(5000);
    flash(t, img);
    ASSERT_EQ(t.check(crc_of(img))[4], 0x00);
    t.nor.erased.clear();
    ASSERT_EQ(t.erase(BOOT_G474_APP_START, 5000)[0], 0x71);
    ASSERT_EQ(t.nor.erased.size(), 1u + 3u);  // the descriptor, then ceil(5000 / 2048) sectors
    EXPECT_EQ(t.nor.erased.front(), boot_desc_addr(&t.fl));
    boot_desc_t d;
    EXPECT_EQ(boot_app_check(&t.fl, &d), BOOT_APP_NO_DESCRIPTOR);
}

TEST(Boot, WritesToTheBootloaderItselfOrPastTheImageRegionAreOutOfRange)
{
    Tester t;
    ASSERT_EQ(t.req({0x10, 0x02}), kProgramming);
    const std::vector<uint8_t> range{0x7F, 0x31, 0x31};
    EXPECT_EQ(t.erase(BOOT_G474_BASE, 2048), range);
    EXPECT_EQ(t.erase(boot_desc_addr(&t.fl), 2048), range);            // the descriptor is the bootloader's
    EXPECT_EQ(t.erase(BOOT_G474_APP_START, 480u * 1024u), range);      // the region plus its descriptor
    EXPECT_EQ(t.erase(BOOT_G474_APP_START + 100, 2048), range);        // not on a sector
    EXPECT_EQ(t.download(BOOT_G474_BASE, 16), (std::vector<uint8_t>{0x7F, 0x34, 0x31}));
    EXPECT_EQ(t.download(BOOT_G474_APP_START - 8, 16), (std::vector<uint8_t>{0x7F, 0x34, 0x31}));
    for (size_t i = 0; i < BOOT_G474_APP_START - BOOT_G474_BASE; ++i) {
        ASSERT_EQ(t.nor.mem[i], 0xFF) << i;  // nothing of the bootloader's region touched
    }
    EXPECT_TRUE(t.nor.erased.empty());
}

TEST(Boot, DownloadingNeedsTheProgrammingSessionAndAnErasedRange)
{
    Tester t;
    EXPECT_EQ(t.download(BOOT_G474_APP_START, 16), (std::vector<uint8_t>{0x7F, 0x34, 0x7F}));  // default session
    EXPECT_EQ(t.erase(BOOT_G474_APP_START, 16), (std::vector<uint8_t>{0x7F, 0x31, 0x7F}));
    ASSERT_EQ(t.req({0x10, 0x02}), kProgramming);
    EXPECT_EQ(t.download(BOOT_G474_APP_START, 16), (std::vector<uint8_t>{0x7F, 0x34, 0x70}));  // not erased
    ASSERT_EQ(t.erase(BOOT_G474_APP_START, 2048)[0], 0x71);
    EXPECT_EQ(t.download(BOOT_G474_APP_START, 4096), (std::vector<uint8_t>{0x7F, 0x34, 0x70}));  // past the erase
    EXPECT_EQ(t.req({0x37}), (std::vector<uint8_t>{0x7F, 0x37, 0x24}));  // no download to end
    EXPECT_EQ(t.check(0), (std::vector<uint8_t>{0x7F, 0x31, 0x24}));      // nothing to check
}

TEST(Boot, ARepeatedBlockIsAnsweredWithoutRewritingAndAWrongCounterIsRefused)
{
    Tester t;
    const auto img = image(3000);
    ASSERT_EQ(t.req({0x10, 0x02}), kProgramming);
    ASSERT_EQ(t.erase(BOOT_G474_APP_START, 3000)[0], 0x71);
    ASSERT_EQ(t.download(BOOT_G474_APP_START, 3000)[0], 0x74);
    ASSERT_EQ(t.block(1, img.data(), 2000), (std::vector<uint8_t>{0x76, 0x01}));
    // the tester lost the answer and sends block 1 again: answered, the image is unchanged
    std::vector<uint8_t> other(2000, 0x00);
    EXPECT_EQ(t.block(1, other.data(), 2000), (std::vector<uint8_t>{0x76, 0x01}));
    EXPECT_EQ(std::memcmp(t.nor.at(BOOT_G474_APP_START), img.data(), 2000), 0);
    EXPECT_EQ(t.block(3, img.data() + 2000, 1000), (std::vector<uint8_t>{0x7F, 0x36, 0x73}));
    // a consecutive frame lost on the way: the request is dropped unanswered, the block can come again
    EXPECT_TRUE(t.block(2, img.data() + 2000, 1000, 5).empty());
    EXPECT_EQ(t.block(2, img.data() + 2000, 1000), (std::vector<uint8_t>{0x76, 0x02}));
    EXPECT_EQ(t.block(3, img.data(), 10), (std::vector<uint8_t>{0x7F, 0x36, 0x71}));  // past the size: suspended
    EXPECT_EQ(t.req({0x37}), (std::vector<uint8_t>{0x77}));
    EXPECT_EQ(t.check(crc_of(img))[4], 0x00);
}

TEST(Boot, ASecondImageIsTakenOnlyOverItsWholeRangeErasedAgain)
{
    // NOR programming ANDs the new image into the old one: a download over flash not
    // erased since the last commit is refused (uploadDownloadNotAccepted)
    Tester t;
    const auto a = image(4096);
    flash(t, a);
    ASSERT_EQ(t.check(crc_of(a))[4], 0x00);
    std::vector<uint8_t> b = a;  // another image for the board: the same vector table and header, another body
    std::reverse(b.begin() + 80, b.end());
    EXPECT_EQ(t.download(BOOT_G474_APP_START, 4096), (std::vector<uint8_t>{0x7F, 0x34, 0x70}));  // no erase
    ASSERT_EQ(t.erase(BOOT_G474_APP_START, 2048)[0], 0x71);  // half of it
    EXPECT_EQ(t.download(BOOT_G474_APP_START, 4096), (std::vector<uint8_t>{0x7F, 0x34, 0x70}));
    ASSERT_EQ(t.erase(BOOT_G474_APP_START, 4096)[0], 0x71);
    flash(t, b);
    EXPECT_EQ(t.check(crc_of(b))[4], 0x00);
}

TEST(Boot, UnknownServicesAndMalformedRequestsGetTheirNegativeResponse)
{
    Tester t;
    EXPECT_EQ(t.req({0x85, 0x01}), (std::vector<uint8_t>{0x7F, 0x85, 0x11}));  // ControlDTCSetting: not here
    EXPECT_EQ(t.req({0x27, 0x01}), (std::vector<uint8_t>{0x7F, 0x27, 0x7F}));  // security access: programming only
    EXPECT_EQ(t.req({0x10, 0x03}), (std::vector<uint8_t>{0x7F, 0x10, 0x12}));
    EXPECT_EQ(t.req({0x10}), (std::vector<uint8_t>{0x7F, 0x10, 0x13}));
    EXPECT_EQ(t.req({0x22, 0xF1, 0x81}), (std::vector<uint8_t>{0x7F, 0x22, 0x31}));  // the application's DID
    EXPECT_EQ(t.req({0x22, 0xF1, 0x80}), (std::vector<uint8_t>{0x62, 0xF1, 0x80, 'B', 'T', '1'}));
    EXPECT_EQ(t.req({0x3E, 0x00}), (std::vector<uint8_t>{0x7E, 0x00}));
    EXPECT_TRUE(t.req({0x3E, 0x80}).empty());  // suppressPosRspMsgIndicationBit
    EXPECT_FALSE(t.b.reset_requested);
    EXPECT_EQ(t.req({0x11, 0x01}), (std::vector<uint8_t>{0x51, 0x01}));
    EXPECT_TRUE(t.b.reset_requested);
}

TEST(Boot, AnImageThatNeverComesUpIsStartedThreeTimesThenTheBootloaderStaysAndTriesAgainAfterAReset)
{
    // boot.h: the bootloader steps the count before each start; the node clears it once up a second
    volatile uint32_t tries = 0x12345678u;  // RAM as it powered up: noise
    EXPECT_TRUE(boot_try_start(&tries, true));
    EXPECT_TRUE(boot_try_start(&tries, false));  // the watchdog's reset: no power-up
    EXPECT_TRUE(boot_try_start(&tries, false));
    EXPECT_FALSE(boot_try_start(&tries, false));  // the fourth: stay, and answer UDS
    EXPECT_TRUE(boot_try_start(&tries, false));   // the tester's reset after a new image: it is tried again
    tries = 0;                                    // the node came up
    for (int i = 0; i < 10; ++i) {
        EXPECT_TRUE(boot_try_start(&tries, false));
        tries = 0;
    }
    EXPECT_TRUE(boot_try_start(&tries, false));
    EXPECT_TRUE(boot_try_start(&tries, false));
    EXPECT_TRUE(boot_try_start(&tries, true));  // a power-up starts the count afresh
    EXPECT_TRUE(boot_try_start(&tries, false));
    EXPECT_TRUE(boot_try_start(&tries, false));
    EXPECT_FALSE(boot_try_start(&tries, false));
}

TEST(Boot, ABlockIsRefusedBeforeAnythingIsWrittenWhenEmptyTooLongOrEndingInsideADoubleWordBeforeTheLast)
{
    // ISO 14229-1 TransferData: 13 for a wrong length (none, or past maxNumberOfBlockLength); a block that
    // is not the download's last must be whole double words, the G4's programming unit (else the next
    // block could not program the rest of its last double word): 31, nothing programmed
    Tester t;
    const auto img = image(8000);
    ASSERT_EQ(t.req({0x10, 0x02}), kProgramming);
    ASSERT_EQ(t.erase(BOOT_G474_APP_START, 8000)[0], 0x71);
    ASSERT_EQ(t.download(BOOT_G474_APP_START, 8000)[0], 0x74);
    EXPECT_EQ(t.req({0x36, 0x01}), (std::vector<uint8_t>{0x7F, 0x36, 0x13}));
    std::vector<uint8_t> big(BOOT_BLOCK_MAX - 1, 0xAA);  // 4089 bytes of data: one past the limit
    EXPECT_EQ(t.block(1, big.data(), big.size()), (std::vector<uint8_t>{0x7F, 0x36, 0x13}));
    EXPECT_EQ(t.block(1, img.data(), 1001), (std::vector<uint8_t>{0x7F, 0x36, 0x31}));
    EXPECT_TRUE(std::all_of(t.nor.at(BOOT_G474_APP_START), t.nor.at(BOOT_G474_APP_START) + 8000,
                            [](uint8_t b) { return b == 0xFF; }));
    EXPECT_EQ(t.block(1, img.data(), 4000), (std::vector<uint8_t>{0x76, 0x01}));
    EXPECT_EQ(t.block(2, img.data() + 4000, 4000), (std::vector<uint8_t>{0x76, 0x02}));  // the last: any length
    EXPECT_EQ(t.req({0x37}), (std::vector<uint8_t>{0x77}));
    EXPECT_EQ(t.check(crc_of(img))[4], 0x00);
}
