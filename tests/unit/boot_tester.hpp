// boot_tester.hpp - the bootloader's unit tests' harness: an in-memory NOR flash with the STM32G474's
// geometry (a test double: a byte array with NOR rules, erase to 0xFF by sector, programming only clears
// bits) and a tester speaking ISO-TP and UDS to the bootloader (boot.h).
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <vector>

extern "C" {
#include "boot.h"
#include "g474_layout.h"
#include "tandem_proto.h"
}

namespace {

struct Nor {
    std::vector<uint8_t> mem = std::vector<uint8_t>(BOOT_G474_SIZE, 0xFF);
    std::vector<uint32_t> erased;  // sector addresses, in order
    uint8_t *at(uint32_t a) { return mem.data() + (a - BOOT_G474_BASE); }
};

int nor_erase(void *ctx, uint32_t addr)
{
    Nor *n = static_cast<Nor *>(ctx);
    std::memset(n->at(addr), 0xFF, BOOT_G474_SECTOR);
    n->erased.push_back(addr);
    return 0;
}
int nor_program(void *ctx, uint32_t addr, const uint8_t *d, uint32_t len)
{
    uint8_t *p = static_cast<Nor *>(ctx)->at(addr);
    for (uint32_t i = 0; i < len; ++i) {
        p[i] &= d[i];
    }
    return 0;
}
int nor_read(void *ctx, uint32_t addr, uint8_t *d, uint32_t len)
{
    std::memcpy(d, static_cast<Nor *>(ctx)->at(addr), len);
    return 0;
}

struct Tester {
    Nor nor;
    boot_flash_t fl{BOOT_G474_BASE, BOOT_G474_SIZE, BOOT_G474_SECTOR, BOOT_G474_APP_START,
                    BOOT_G474_BASE + BOOT_G474_SIZE, nor_erase, nor_program, nor_read, &nor,
                    BOOT_G474_RAM_BASE, BOOT_G474_RAM_SIZE, BOOT_G474_KEY_ADDR, next_seed,
                    TANDEM_BOARD_G474};
    boot_t b{};
    // the seeds SecurityAccess hands out: a counter (a board's RNG; here the test knows what comes)
    static uint32_t next_seed(void *) { return ++seeds; }
    static inline uint32_t seeds = 0x5EED0000;
    std::vector<std::vector<uint8_t>> out;  // single-frame payloads and flow controls received

    static void sent(void *ctx, const hal_can_frame_t *f)
    {
        EXPECT_EQ(f->id, TANDEM_PROTO_UDS_RESPONSE_FRAME_ID);
        static_cast<Tester *>(ctx)->out.emplace_back(f->data, f->data + f->dlc);
    }
    Tester() { boot_init(&b, &fl, sent, this, false); }

    // an ISO-TP request (single frame, or first + consecutive frames) and the last response's payload
    std::vector<uint8_t> req(const std::vector<uint8_t> &d, int drop_cf = -1)
    {
        out.clear();
        hal_can_frame_t f{TANDEM_PROTO_UDS_REQUEST_FRAME_ID, 0, {}};
        if (d.size() <= 7) {
            f.dlc = (uint8_t)(d.size() + 1);
            f.data[0] = (uint8_t)d.size();
            std::memcpy(f.data + 1, d.data(), d.size());
            boot_on_frame(&b, &f);
        } else {
            f.dlc = 8;
            f.data[0] = (uint8_t)(0x10 | (d.size() >> 8));
            f.data[1] = (uint8_t)d.size();
            std::memcpy(f.data + 2, d.data(), 6);
            boot_on_frame(&b, &f);
            EXPECT_EQ(out.at(0), (std::vector<uint8_t>{0x30, 0x00, 0x00}));  // clear to send, no limits
            size_t at = 6;
            for (int sn = 1; at < d.size(); ++sn) {
                const size_t k = std::min<size_t>(7, d.size() - at);
                f.dlc = (uint8_t)(k + 1);
                f.data[0] = (uint8_t)(0x20 | (sn & 15));
                std::memcpy(f.data + 1, d.data() + at, k);
                if (sn != drop_cf) {
                    boot_on_frame(&b, &f);
                }
                at += k;
            }
        }
        if (out.empty() || out.back()[0] > 7) {
            return {};
        }
        return std::vector<uint8_t>(out.back().begin() + 1, out.back().begin() + 1 + out.back()[0]);
    }
    static std::vector<uint8_t> be(uint32_t v) { return {uint8_t(v >> 24), uint8_t(v >> 16), uint8_t(v >> 8), uint8_t(v)}; }
    std::vector<uint8_t> erase(uint32_t addr, uint32_t len)
    {
        std::vector<uint8_t> r{0x31, 0x01, 0xFF, 0x00, 0x44};
        for (uint8_t x : be(addr)) r.push_back(x);
        for (uint8_t x : be(len)) r.push_back(x);
        return req(r);
    }
    std::vector<uint8_t> download(uint32_t addr, uint32_t len)
    {
        std::vector<uint8_t> r{0x34, 0x00, 0x44};
        for (uint8_t x : be(addr)) r.push_back(x);
        for (uint8_t x : be(len)) r.push_back(x);
        return req(r);
    }
    std::vector<uint8_t> block(uint8_t seq, const uint8_t *d, size_t n, int drop_cf = -1)
    {
        std::vector<uint8_t> r{0x36, seq};
        r.insert(r.end(), d, d + n);
        return req(r, drop_cf);
    }
    std::vector<uint8_t> check(uint32_t crc)
    {
        std::vector<uint8_t> r{0x31, 0x01, 0x02, 0x02};
        for (uint8_t x : be(crc)) r.push_back(x);
        return req(r);
    }
};

const std::vector<uint8_t> kProgramming{0x50, 0x02, 0x00, 0x32, 0x01, 0xF4};

// n bytes of an application for this board: its vector table (the stack at the top of RAM, the reset
// handler and one more inside the image, the rest 0), then a pattern
std::vector<uint8_t> image(size_t n)
{
    std::vector<uint8_t> v(n);
    for (size_t i = 0; i < n; ++i) v[i] = (uint8_t)(i * 7 + (i >> 8));
    // a vector table (stack, reset, NMI; entry 7 the header's address) and the header after it, as
    // firmware/boot/image_header.h lays them out: "TNDM", "G474", the link address, version 1
    const uint32_t words[20] = {BOOT_G474_RAM_BASE + BOOT_G474_RAM_SIZE, BOOT_G474_APP_START + 0x101u,
                                BOOT_G474_APP_START + 0x121u, 0, 0, 0, 0, BOOT_G474_APP_START + 0x40u, 0, 0, 0, 0,
                                0, 0, 0, 0, 0x4D444E54u, 0x34373447u, BOOT_G474_APP_START, 1};
    for (int k = 0; k < 20 && 4 * k + 3 < (int)n; ++k) {
        for (int b = 0; b < 4; ++b) v[4 * k + b] = (uint8_t)(words[k] >> (8 * b));
    }
    return v;
}

// a whole download of img in blocks of the size the bootloader offers; the last response
void flash(Tester &t, const std::vector<uint8_t> &img)
{
    ASSERT_EQ(t.req({0x10, 0x02}), kProgramming);
    ASSERT_EQ(t.erase(BOOT_G474_APP_START, (uint32_t)img.size()), (std::vector<uint8_t>{0x71, 0x01, 0xFF, 0x00, 0x00}));
    const auto dl = t.download(BOOT_G474_APP_START, (uint32_t)img.size());
    ASSERT_EQ(dl.size(), 4u);
    ASSERT_EQ(dl[0], 0x74);
    const size_t block = ((size_t)dl[2] << 8 | dl[3]) - 2;
    EXPECT_EQ(block % 8, 0u);  // whole double words, the STM32's programming unit
    uint8_t seq = 1;
    for (size_t at = 0; at < img.size(); at += block, ++seq) {
        ASSERT_EQ(t.block(seq, img.data() + at, std::min(block, img.size() - at)), (std::vector<uint8_t>{0x76, seq}));
    }
    ASSERT_EQ(t.req({0x37}), (std::vector<uint8_t>{0x77}));
}

uint32_t crc_of(const std::vector<uint8_t> &v) { return boot_crc32(0, v.data(), (uint32_t)v.size()); }

}  // namespace
