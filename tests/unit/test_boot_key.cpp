// The bus key's slot in the bootloader (firmware/boot/boot_key.c, boot_security.c) on the in-memory NOR
// flash of boot_tester.hpp: an empty slot takes a key in the programming session, a held key is replaced only
// after SecurityAccess with it (the new key wrapped), wrong answers lock, a torn slot is no key.
#include "boot_tester.hpp"

namespace {
const std::vector<uint8_t> kKeyA(16, 0xA5), kKeyB{1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16};

std::vector<uint8_t> write_key(Tester &t, const std::vector<uint8_t> &wire)
{
    std::vector<uint8_t> r{0x2E, 0xF1, 0xA0};
    r.insert(r.end(), wire.begin(), wire.end());
    return t.req(r);
}

// SecurityAccess with key: the seed asked for, the answer made from it; the seed
uint32_t unlock(Tester &t, const std::vector<uint8_t> &key, std::vector<uint8_t> *last = nullptr)
{
    const auto seed = t.req({0x27, 0x01});
    EXPECT_EQ(seed.size(), 6u);
    const uint32_t s = (uint32_t)seed[2] << 24 | (uint32_t)seed[3] << 16 | (uint32_t)seed[4] << 8 | seed[5];
    uint8_t a[4];
    boot_security_answer(key.data(), s, a);
    const auto r = t.req({0x27, 0x02, a[0], a[1], a[2], a[3]});
    if (last) *last = r;
    return s;
}
}  // namespace

TEST(BootKey, AnEmptySlotTakesAKeyInTheProgrammingSessionAndSaysSoWithoutShowingIt)
{
    Tester t;
    uint8_t k[16];
    EXPECT_FALSE(boot_key_read(&t.fl, k));
    EXPECT_EQ(t.req({0x22, 0xF1, 0xA0}), (std::vector<uint8_t>{0x62, 0xF1, 0xA0, 0x00}));
    EXPECT_EQ(write_key(t, kKeyA), (std::vector<uint8_t>{0x7F, 0x2E, 0x7F}));  // default session: refused
    ASSERT_EQ(t.req({0x10, 0x02}), kProgramming);
    EXPECT_EQ(t.req({0x27, 0x01}), (std::vector<uint8_t>{0x67, 0x01, 0, 0, 0, 0}));  // nothing to unlock: seed 0
    EXPECT_EQ(write_key(t, kKeyA), (std::vector<uint8_t>{0x6E, 0xF1, 0xA0}));
    ASSERT_TRUE(boot_key_read(&t.fl, k));
    EXPECT_EQ(std::vector<uint8_t>(k, k + 16), kKeyA);
    EXPECT_EQ(t.req({0x22, 0xF1, 0xA0}), (std::vector<uint8_t>{0x62, 0xF1, 0xA0, 0x01}));
    // the slot is the bootloader region's last page, outside the application's
    EXPECT_EQ(BOOT_G474_KEY_ADDR + BOOT_G474_SECTOR, BOOT_G474_APP_START);
    EXPECT_EQ(t.nor.erased, (std::vector<uint32_t>{BOOT_G474_KEY_ADDR}));
}

TEST(BootKey, AProvisionedKeyIsReplacedOnlyAfterSecurityAccessWithItAndTravelsWrapped)
{
    Tester t;
    ASSERT_EQ(t.req({0x10, 0x02}), kProgramming);
    ASSERT_EQ(write_key(t, kKeyA), (std::vector<uint8_t>{0x6E, 0xF1, 0xA0}));
    EXPECT_EQ(write_key(t, kKeyB), (std::vector<uint8_t>{0x7F, 0x2E, 0x33}));  // securityAccessDenied
    std::vector<uint8_t> r;
    const uint32_t seed = unlock(t, kKeyA, &r);
    EXPECT_NE(seed, 0u);
    ASSERT_EQ(r, (std::vector<uint8_t>{0x67, 0x02}));
    uint8_t pad[16];
    boot_key_wrap(kKeyA.data(), seed, pad);
    std::vector<uint8_t> wire(16);
    for (int i = 0; i < 16; ++i) wire[i] = (uint8_t)(kKeyB[i] ^ pad[i]);
    EXPECT_NE(wire, kKeyB);  // an eavesdropper without the old key does not read the new one
    ASSERT_EQ(write_key(t, wire), (std::vector<uint8_t>{0x6E, 0xF1, 0xA0}));
    uint8_t k[16];
    ASSERT_TRUE(boot_key_read(&t.fl, k));
    EXPECT_EQ(std::vector<uint8_t>(k, k + 16), kKeyB);
    EXPECT_EQ(write_key(t, kKeyA), (std::vector<uint8_t>{0x7F, 0x2E, 0x33}));  // locked again after a write
}

TEST(BootKey, WrongAnswersAreRefusedAndThreeLockSecurityAccessUntilAReset)
{
    Tester t;
    ASSERT_EQ(t.req({0x10, 0x02}), kProgramming);
    ASSERT_EQ(write_key(t, kKeyA), (std::vector<uint8_t>{0x6E, 0xF1, 0xA0}));
    EXPECT_EQ(t.req({0x27, 0x02, 1, 2, 3, 4}), (std::vector<uint8_t>{0x7F, 0x27, 0x24}));  // no seed asked for
    std::vector<uint8_t> r;
    unlock(t, kKeyB, &r);
    EXPECT_EQ(r, (std::vector<uint8_t>{0x7F, 0x27, 0x35}));  // invalidKey
    unlock(t, kKeyB, &r);
    EXPECT_EQ(r, (std::vector<uint8_t>{0x7F, 0x27, 0x35}));
    unlock(t, kKeyB, &r);
    EXPECT_EQ(r, (std::vector<uint8_t>{0x7F, 0x27, 0x36}));  // exceededNumberOfAttempts
    EXPECT_EQ(t.req({0x27, 0x01}), (std::vector<uint8_t>{0x7F, 0x27, 0x36}));  // even with the right key now
    EXPECT_EQ(write_key(t, kKeyB), (std::vector<uint8_t>{0x7F, 0x2E, 0x33}));
    uint8_t k[16];
    ASSERT_TRUE(boot_key_read(&t.fl, k));
    EXPECT_EQ(std::vector<uint8_t>(k, k + 16), kKeyA);
}

TEST(BootKey, ATornOrForeignSlotIsNoKey)
{
    Tester t;
    ASSERT_EQ(t.req({0x10, 0x02}), kProgramming);
    ASSERT_EQ(write_key(t, kKeyA), (std::vector<uint8_t>{0x6E, 0xF1, 0xA0}));
    uint8_t k[16];
    for (uint32_t byte : {0u, 4u, 19u, 20u}) {  // the magic, the key, the check: a set bit cleared in each
        Tester u;
        u.nor.mem = t.nor.mem;
        uint8_t &b = *u.nor.at(BOOT_G474_KEY_ADDR + byte);
        ASSERT_NE(b, 0) << "byte " << byte;  // NOR programming clears bits: a torn byte lost a set one
        b &= (uint8_t)(b - 1);
        EXPECT_FALSE(boot_key_read(&u.fl, k)) << "byte " << byte;
    }
}

TEST(BootKey, WhereAKeyIsHeldProgrammingNeedsSecurityAccessWithIt)
{
    // whoever may replace the image could read the key out with an image of their own
    Tester t;
    ASSERT_EQ(t.req({0x10, 0x02}), kProgramming);
    ASSERT_EQ(write_key(t, kKeyA), (std::vector<uint8_t>{0x6E, 0xF1, 0xA0}));
    EXPECT_EQ(t.erase(BOOT_G474_APP_START, 4096), (std::vector<uint8_t>{0x7F, 0x31, 0x33}));
    EXPECT_EQ(t.download(BOOT_G474_APP_START, 4096), (std::vector<uint8_t>{0x7F, 0x34, 0x33}));
    EXPECT_EQ(t.check(0), (std::vector<uint8_t>{0x7F, 0x31, 0x33}));
    EXPECT_EQ(t.req({0x37}), (std::vector<uint8_t>{0x7F, 0x37, 0x33}));
    std::vector<uint8_t> r;
    const uint32_t seed = unlock(t, kKeyA, &r);
    ASSERT_EQ(r, (std::vector<uint8_t>{0x67, 0x02}));
    // unlocked: a second seed request says 0 and keeps the unlock's seed for the key's wrapping
    EXPECT_EQ(t.req({0x27, 0x01}), (std::vector<uint8_t>{0x67, 0x01, 0, 0, 0, 0}));
    const std::vector<uint8_t> img = image(2048);  // one block
    ASSERT_EQ(t.erase(BOOT_G474_APP_START, 2048), (std::vector<uint8_t>{0x71, 0x01, 0xFF, 0x00, 0x00}));
    const auto dl = t.download(BOOT_G474_APP_START, (uint32_t)img.size());
    ASSERT_EQ(dl.at(0), 0x74);
    ASSERT_EQ(t.block(1, img.data(), img.size()), (std::vector<uint8_t>{0x76, 0x01}));
    ASSERT_EQ(t.req({0x37}), (std::vector<uint8_t>{0x77}));
    ASSERT_EQ(t.check(crc_of(img)), (std::vector<uint8_t>{0x71, 0x01, 0x02, 0x02, 0x00}));
    // a key replacement in the same unlock is wrapped with that seed's pad
    uint8_t pad[16];
    boot_key_wrap(kKeyA.data(), seed, pad);
    std::vector<uint8_t> wire(16);
    for (int i = 0; i < 16; ++i) wire[i] = (uint8_t)(kKeyB[i] ^ pad[i]);
    ASSERT_EQ(write_key(t, wire), (std::vector<uint8_t>{0x6E, 0xF1, 0xA0}));
    uint8_t k[16];
    ASSERT_TRUE(boot_key_read(&t.fl, k));
    EXPECT_EQ(std::vector<uint8_t>(k, k + 16), kKeyB);
    // a session change locks again
    ASSERT_EQ(t.req({0x10, 0x02}), kProgramming);
    EXPECT_EQ(t.erase(BOOT_G474_APP_START, 4096), (std::vector<uint8_t>{0x7F, 0x31, 0x33}));
}
