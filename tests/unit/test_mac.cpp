// The MAC of the authenticated host traffic (firmware/proto/tandem_mac.h) against the standards' own
// examples: FIPS 197 appendix C.1 for AES-128, RFC 4493 section 4 for AES-CMAC (its subkeys and its
// four messages), the S-box rebuilt from its definition, and the frame MAC's coverage of each input.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

extern "C" {
#include "tandem_mac.h"
}

namespace {

std::vector<uint8_t> hex(const std::string &s)
{
    std::vector<uint8_t> out;
    std::string digits;
    for (char c : s) {
        if (c != ' ') {
            digits += c;
        }
    }
    for (size_t i = 0; i + 1 < digits.size(); i += 2) {
        out.push_back((uint8_t)std::stoul(digits.substr(i, 2), nullptr, 16));
    }
    return out;
}

std::string tohex(const uint8_t *p, size_t n)
{
    static const char *d = "0123456789abcdef";
    std::string s;
    for (size_t i = 0; i < n; ++i) {
        s += d[p[i] >> 4];
        s += d[p[i] & 15];
    }
    return s;
}

tandem_mac_key_t key_of(const std::string &h)
{
    tandem_mac_key_t k;
    tandem_mac_key_init(&k, hex(h).data());
    return k;
}

const char *kRfcKey = "2b7e1516 28aed2a6 abf71588 09cf4f3c";
const char *kRfcMsg = "6bc1bee2 2e409f96 e93d7e11 7393172a ae2d8a57 1e03ac9c 9eb76fac 45af8e51"
                      "30c81c46 a35ce411 e5fbc119 1a0a52ef f69f2445 df4f9b17 ad2b417b e66c3710";

}  // namespace

namespace {
// AES-128 written again from FIPS 197's definitions alone, byte by byte (the S-box as the inverse and affine
// map, MixColumns as the matrix product in GF(2^8)): what the table-driven rounds are checked against
uint8_t gf_mul(uint8_t a, uint8_t b)
{
    uint8_t p = 0;
    while (b) {
        if (b & 1) p ^= a;
        a = (uint8_t)((a << 1) ^ ((a & 0x80) ? 0x1B : 0));
        b >>= 1;
    }
    return p;
}
uint8_t sbox_def(uint8_t v)
{
    uint8_t inv = 0;
    for (int c = 1; c < 256 && v; ++c) {
        if (gf_mul(v, (uint8_t)c) == 1) inv = (uint8_t)c;
    }
    uint8_t s = inv;
    for (int i = 1; i <= 4; ++i) s ^= (uint8_t)((inv << i) | (inv >> (8 - i)));
    return (uint8_t)(s ^ 0x63);
}
void aes_def(const uint8_t round[176], uint8_t st[16])
{
    static uint8_t sb[256];
    static bool ready = false;
    if (!ready) {
        for (int v = 0; v < 256; ++v) sb[v] = sbox_def((uint8_t)v);
        ready = true;
    }
    for (int i = 0; i < 16; ++i) st[i] ^= round[i];
    for (int r = 1; r <= 10; ++r) {
        uint8_t t[16];
        for (int c = 0; c < 4; ++c) {
            for (int row = 0; row < 4; ++row) t[4 * c + row] = sb[st[4 * ((c + row) % 4) + row]];
        }
        if (r < 10) {
            static const uint8_t m[4][4] = {{2, 3, 1, 1}, {1, 2, 3, 1}, {1, 1, 2, 3}, {3, 1, 1, 2}};
            uint8_t u[16];
            for (int c = 0; c < 4; ++c) {
                for (int row = 0; row < 4; ++row) {
                    uint8_t acc = 0;
                    for (int j = 0; j < 4; ++j) acc ^= gf_mul(m[row][j], t[4 * c + j]);
                    u[4 * c + row] = acc;
                }
            }
            std::copy(u, u + 16, t);
        }
        for (int i = 0; i < 16; ++i) st[i] = (uint8_t)(t[i] ^ round[16 * r + i]);
    }
}
}  // namespace

TEST(Aes, EncryptsFips197AppendixC1)
{
    tandem_mac_key_t k = key_of("000102030405060708090a0b0c0d0e0f");
    std::vector<uint8_t> b = hex("00112233445566778899aabbccddeeff");
    tandem_aes128_encrypt(&k, b.data());
    EXPECT_EQ(tohex(b.data(), 16), "69c4e0d86a7b0430d8cdb78070b4c55a");
}

TEST(Aes, SboxIsTheInverseInGf256ThenTheAffineMap)
{
    // FIPS 197 5.1.1, rebuilt from the definition (sbox_def); the table's one public use shows each entry: the
    // first round key word of a key of all v is S(v) ^ 1 ^ v
    for (int v = 0; v < 256; ++v) {
        const uint8_t s = sbox_def((uint8_t)v);
        uint8_t key[16];
        for (auto &b : key) b = (uint8_t)v;
        tandem_mac_key_t k;
        tandem_mac_key_init(&k, key);
        // w4 = w0 ^ SubWord(RotWord(w3)) ^ Rcon1: its byte 1 is v ^ S(v)
        EXPECT_EQ(k.round[17], (uint8_t)(v ^ s)) << "S(" << v << ")";
    }
}

TEST(Cmac, SubkeysAreRfc4493s)
{
    tandem_mac_key_t k = key_of(kRfcKey);
    EXPECT_EQ(tohex(k.k1, 16), "fbeed618357133667c85e08f7236a8de");
    EXPECT_EQ(tohex(k.k2, 16), "f7ddac306ae266ccf90bc11ee46d513b");
}

TEST(Cmac, TagsRfc4493sFourExamples)
{
    tandem_mac_key_t k = key_of(kRfcKey);
    const std::vector<uint8_t> m = hex(kRfcMsg);
    const struct {
        uint32_t len;
        const char *tag;
    } ex[] = {{0, "bb1d6929e95937287fa37d129b756746"},
              {16, "070a16b46b4d4144f79bdd9dd04a287c"},
              {40, "dfa66747de9ae63030ca32611497c827"},
              {64, "51f0bebf7e3b9d92fc49741779363cfe"}};
    for (const auto &e : ex) {
        uint8_t tag[16];
        tandem_cmac(&k, m.data(), e.len, tag);
        EXPECT_EQ(tohex(tag, 16), e.tag) << "Mlen " << e.len;
    }
}

TEST(FrameMac, IsTheCmacsFirstFourBytesOfTheLaidOutMessage)
{
    // the layout of tandem_mac.h: id (2, big-endian), dlc, data, a (4), b (4)
    tandem_mac_key_t k = key_of(kRfcKey);
    const uint8_t data[3] = {0xA1, 0xB2, 0xC3};
    const std::vector<uint8_t> msg = hex("0600 03 a1b2c3 01020304 0a0b0c0d");
    uint8_t tag[16];
    tandem_cmac(&k, msg.data(), (uint32_t)msg.size(), tag);
    const uint32_t want = (uint32_t)tag[0] << 24 | (uint32_t)tag[1] << 16 | (uint32_t)tag[2] << 8 | tag[3];
    EXPECT_EQ(tandem_mac_frame(&k, 0x600, data, 3, 0x01020304u, 0x0A0B0C0Du), want);
}

TEST(FrameMac, ChangesWithEveryBitOfIdDataSessionAndFreshness)
{
    tandem_mac_key_t k = key_of(kRfcKey);
    uint8_t data[8] = {1, 2, 3, 4, 5, 6, 7, 8};
    const uint32_t base = tandem_mac_frame(&k, 0x600, data, 8, 7, 9);
    int same = 0;
    for (int bit = 0; bit < 64; ++bit) {
        data[bit / 8] ^= (uint8_t)(1u << (bit % 8));
        same += tandem_mac_frame(&k, 0x600, data, 8, 7, 9) == base;
        data[bit / 8] ^= (uint8_t)(1u << (bit % 8));
    }
    for (int bit = 0; bit < 11; ++bit) {
        same += tandem_mac_frame(&k, (uint16_t)(0x600 ^ (1u << bit)), data, 8, 7, 9) == base;
    }
    for (int bit = 0; bit < 32; ++bit) {
        same += tandem_mac_frame(&k, 0x600, data, 8, 7u ^ (1u << bit), 9) == base;
        same += tandem_mac_frame(&k, 0x600, data, 8, 7, 9u ^ (1u << bit)) == base;
    }
    same += tandem_mac_frame(&k, 0x600, data, 7, 7, 9) == base;  // a shorter frame is another message
    EXPECT_EQ(same, 0);
    tandem_mac_key_t other = key_of("2b7e151628aed2a6abf7158809cf4f3d");
    EXPECT_NE(tandem_mac_frame(&other, 0x600, data, 8, 7, 9), base);
}


TEST(Aes, TheRoundsAgreeWithTheDefinitionOnBlocksThatTakeEveryByteValueInEveryPlace)
{
    // 256 blocks: block v holds v + 17 i in byte i, so every value meets every position of the first round,
    // and the later rounds see what the cipher makes of them
    tandem_mac_key_t k = key_of(kRfcKey);
    int differ = 0;
    for (int v = 0; v < 256; ++v) {
        uint8_t a[16], b[16];
        for (int i = 0; i < 16; ++i) a[i] = b[i] = (uint8_t)(v + 17 * i);
        tandem_aes128_encrypt(&k, a);
        aes_def(k.round, b);
        differ += std::memcmp(a, b, 16) != 0;
    }
    EXPECT_EQ(differ, 0);
}
