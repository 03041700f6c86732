// Host transports and the controller node's frame handling.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>

#include <unistd.h>

#include <cstring>
#include <vector>

extern "C" {
#include "decimal.h"
#include "tandem_e2e.h"
#include "fw_app.h"
#include "socketcand_text.h"
#include "tandem_bus.h"
#include "tandem_hub.h"
#include "tandem_proto.h"
}

#include "app_auth.hpp"

TEST(Socketcand, send_and_frame_elements_round_trip)
{
    hal_can_frame_t f{0x181, 3, {0xde, 0x01, 0xff}};
    char line[96];
    int n = socketcand_format_send(line, sizeof line, &f);
    EXPECT_STREQ(line, "< send 181 3 DE 01 FF >");
    hal_can_frame_t g{};
    ASSERT_TRUE(socketcand_parse_send(line, (size_t)n, &g));
    EXPECT_EQ(g.id, 0x181u);
    EXPECT_EQ(g.dlc, 3);
    EXPECT_EQ(std::memcmp(g.data, f.data, 3), 0);
    n = socketcand_format_frame(line, sizeof line, &f, 12, 345);
    EXPECT_STREQ(line, "< frame 181 12.000345 DE01FF >");
    ASSERT_TRUE(socketcand_parse_frame(line, (size_t)n, &g));
    EXPECT_EQ(g.dlc, 3);
    EXPECT_FALSE(socketcand_parse_frame("< frame 1234 1.0 00 >", 21, &g)); /* not an 11-bit id */
    EXPECT_FALSE(socketcand_parse_send("< send 181 9 >", 14, &g));        /* dlc > 8 */
}

TEST(Decimal, parses_exactly_and_rejects_garbage)
{
    int32_t m;
    int8_t e;
    ASSERT_TRUE(decimal_parse("-12.50e-3", &m, &e));
    EXPECT_EQ(m, -125);
    EXPECT_EQ(e, -4);
    ASSERT_TRUE(decimal_parse("800", &m, &e));
    EXPECT_EQ(m, 8);
    EXPECT_EQ(e, 2);
    EXPECT_FALSE(decimal_parse("8x", &m, &e));
    EXPECT_FALSE(decimal_parse("", &m, &e));
    EXPECT_FALSE(decimal_parse("99999999999", &m, &e));
}

TEST(Decimal, formats_as_plain_text_that_parses_back_to_the_same_value)
{
    char b[64];
    const struct {
        int32_t m;
        int8_t e;
        const char *text;
    } cases[] = {{-125, -4, "-0.0125"}, {8, 2, "800"}, {0, 3, "0"}, {12345, -2, "123.45"}, {5, -1, "0.5"},
                 {-2147483647, 0, "-2147483647"}, {7, -9, "0.000000007"},
                 {8, 9, "8e9"}, {-123456789, 0, "-123456789"}};
    for (const auto &c : cases) {
        ASSERT_TRUE(decimal_format(c.m, c.e, b, sizeof b)) << c.text;
        EXPECT_STREQ(b, c.text);
        int32_t m;
        int8_t e;
        ASSERT_TRUE(decimal_parse(b, &m, &e));
        EXPECT_EQ((double)m * std::pow(10.0, e), (double)c.m * std::pow(10.0, c.e)) << c.text;
    }
    EXPECT_FALSE(decimal_format(123456, -2, b, 4));  // "1234.56" does not fit 4 bytes
}

TEST(Hub, frames_reach_every_other_client_in_order_and_not_the_sender)
{
    char err[256];
    tandem_hub_t *h = tandem_hub_start("127.0.0.1", 0, err, sizeof err);
    ASSERT_NE(h, nullptr) << err;
    std::string url = "hub:127.0.0.1:" + std::to_string(tandem_hub_port(h));
    tandem_bus_t *a = tandem_bus_open(url.c_str(), err, sizeof err);
    tandem_bus_t *b = tandem_bus_open(url.c_str(), err, sizeof err);
    tandem_bus_t *c = tandem_bus_open(url.c_str(), err, sizeof err);
    ASSERT_TRUE(a && b && c) << err;
    for (int i = 0; i < 100; ++i) {
        hal_can_frame_t f{(uint32_t)(0x100 + i), 1, {(uint8_t)i}};
        ASSERT_EQ(tandem_bus_send(a, &f), 0);
    }
    for (tandem_bus_t *rx : {b, c}) {
        for (int i = 0; i < 100; ++i) {
            hal_can_frame_t f{};
            ASSERT_EQ(tandem_bus_recv(rx, &f, 2000), 1);
            EXPECT_EQ(f.id, (uint32_t)(0x100 + i));
            EXPECT_EQ(f.data[0], i);
        }
    }
    hal_can_frame_t f{};
    EXPECT_EQ(tandem_bus_recv(a, &f, 50), 0); /* the sender does not hear itself */
    tandem_bus_close(a);
    tandem_bus_close(b);
    tandem_bus_close(c);
    tandem_hub_stop(h);
}

TEST(Hub, a_wait_under_a_millisecond_waits_its_whole_time_and_a_frame_ends_it)
{
    // a wait to a deadline inside a millisecond (the HIL's last part of a period): counted in whole
    // milliseconds it returned at once, and the caller spun there at a real-time priority
    char err[256];
    tandem_hub_t *h = tandem_hub_start("127.0.0.1", 0, err, sizeof err);
    ASSERT_NE(h, nullptr) << err;
    const std::string url = "hub:127.0.0.1:" + std::to_string(tandem_hub_port(h));
    tandem_bus_t *a = tandem_bus_open(url.c_str(), err, sizeof err);
    tandem_bus_t *b = tandem_bus_open(url.c_str(), err, sizeof err);
    ASSERT_TRUE(a && b) << err;
    hal_can_frame_t f{};
    for (long us : {300L, 900L}) {
        const auto t0 = std::chrono::steady_clock::now();
        EXPECT_EQ(tandem_bus_recv_us(b, &f, us), 0);
        const auto waited = std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::steady_clock::now() - t0);
        EXPECT_GE(waited.count(), us);  // at least its time (a busy machine only adds to it)
    }
    const hal_can_frame_t g{0x123, 1, {7}};
    ASSERT_EQ(tandem_bus_send(a, &g), 0);
    ASSERT_EQ(tandem_bus_recv_us(b, &f, 2000000L), 1);
    EXPECT_EQ(f.id, 0x123u);
    tandem_bus_close(a);
    tandem_bus_close(b);
    tandem_hub_stop(h);
}

TEST(Bus, unknown_url_and_missing_hub_give_clear_errors)
{
    char err[256] = "";
    EXPECT_EQ(tandem_bus_open("carrier-pigeon:1", err, sizeof err), nullptr);
    EXPECT_NE(std::string(err).find("unknown bus"), std::string::npos);
    EXPECT_EQ(tandem_bus_open("hub:127.0.0.1:1", err, sizeof err), nullptr);
    EXPECT_NE(std::string(err).find("cannot connect"), std::string::npos);
}

TEST(Bus, socketcan_is_used_where_the_kernel_has_it_and_explained_where_not)
{
    char err[256] = "";
    tandem_bus_t *b = tandem_bus_open("socketcan:vcan0", err, sizeof err);
    if (!b) {
        // no AF_CAN in this kernel, or no vcan0: the message says which and what to do
        // (the real SocketCAN path runs in the vcan VM suite, tests/py/test_vcan.py)
        const std::string e = err;
        const bool no_af_can = e.find("this kernel has no SocketCAN") != std::string::npos &&
                               e.find("vcan-vm") != std::string::npos;
        const bool no_if = e.find("no CAN interface 'vcan0'") != std::string::npos &&
                           e.find("vcan up") != std::string::npos;
        EXPECT_TRUE(no_af_can || no_if) << e;
        return;
    }
    hal_can_frame_t f{0x123, 2, {1, 2}};
    EXPECT_EQ(tandem_bus_send(b, &f), 0);
    tandem_bus_close(b);
}

TEST(Bus, inproc_broadcasts_to_the_other_endpoints_of_a_name)
{
    char err[64];
    tandem_bus_t *a = tandem_bus_open("inproc:t", err, sizeof err);
    tandem_bus_t *b = tandem_bus_open("inproc:t", err, sizeof err);
    tandem_bus_t *other = tandem_bus_open("inproc:u", err, sizeof err);
    hal_can_frame_t f{0x80, 1, {7}}, g{};
    tandem_bus_send(a, &f);
    EXPECT_EQ(tandem_bus_recv(b, &g, 0), 1);
    EXPECT_EQ(g.data[0], 7);
    EXPECT_EQ(tandem_bus_recv(a, &g, 0), 0);
    EXPECT_EQ(tandem_bus_recv(other, &g, 0), 0);
    tandem_bus_close(a);
    tandem_bus_close(b);
    tandem_bus_close(other);
}

namespace {
std::vector<hal_can_frame_t> g_sent;
void capture(void *, const hal_can_frame_t *f) { g_sent.push_back(*f); }
}  // namespace

TEST(FwApp, counts_and_ignores_unknown_ids_and_wrong_lengths)
{
    static fw_app_t app;
    fw_hooks_t hooks{capture, nullptr, nullptr};
    g_sent.clear();
    fw_app_init(&app, &hooks, nullptr);
    hal_can_frame_t unknown{0x123, 8, {}};
    hal_can_frame_t short_sync{TANDEM_PROTO_SYNC_FRAME_ID, 0, {}};
    hal_can_frame_t long_sensors{TANDEM_PROTO_SENSORS_FRAME_ID, 6, {}};
    fw_app_on_frame(&app, &unknown);
    fw_app_on_frame(&app, &short_sync);
    fw_app_on_frame(&app, &long_sensors);
    EXPECT_EQ(app.unknown_ids, 1u);
    EXPECT_EQ(app.bad_dlcs, 2u);
    EXPECT_EQ(app.steps, 0u);
    EXPECT_EQ(g_sent.size(), 1u); /* only the boot-up heartbeat */
}

constexpr uint8_t kHostNode = 16;  // params.csv: ctl.host_node

TEST(FwApp, out_of_range_parameter_write_gets_an_error_reply)
{
    static fw_app_t app;
    fw_hooks_t hooks = app_auth::hooks(capture);
    fw_app_init(&app, &hooks, nullptr);
    g_sent.clear();
    struct tandem_proto_host_cmd_t c = {1, 3, (uint8_t)ctl_param_find("ctl.kpmd"), 0, -5, kHostNode};
    app_auth::send(app, c, 1);
    ASSERT_EQ(g_sent.size(), 2u); /* the reply and its MAC frame */
    struct tandem_proto_host_reply_t r;
    ASSERT_EQ(tandem_proto_host_reply_unpack(&r, g_sent[0].data, g_sent[0].dlc), 0);
    EXPECT_EQ(r.status, 2); /* out of range */
    EXPECT_EQ(r.seq, 3);
    EXPECT_NEAR((double)app.params.v[ctl_param_find("ctl.kpmd")], 900.0, 1e-9); /* unchanged */
}

TEST(FwApp, takes_an_input_only_once_a_cycle_and_only_with_its_own_syncs_counter)
{
    static fw_app_t app;
    fw_hooks_t hooks{capture, nullptr, nullptr};
    fw_app_init(&app, &hooks, nullptr);
    uint8_t buf[8];
    struct tandem_proto_sync_t sy = {37};
    hal_can_frame_t sync{TANDEM_PROTO_SYNC_FRAME_ID, (uint8_t)tandem_proto_sync_pack(buf, &sy, 8), {}};
    std::memcpy(sync.data, buf, 8);
    fw_app_on_frame(&app, &sync);
    auto fb = [](int alive, int32_t counts) {
        struct tandem_proto_drive1_fb_t d = {};
        d.enc_counts = counts;
        d.alive = (uint8_t)alive;
        hal_can_frame_t f{TANDEM_PROTO_DRIVE1_FB_FRAME_ID, TANDEM_PROTO_DRIVE1_FB_LENGTH, {}};
        tandem_proto_drive1_fb_pack(f.data, &d, 8);
        return f;
    };
    // a stale copy: last cycle's frame (SYNC 36) sent again is not this cycle's input
    hal_can_frame_t stale = fb(36 & 0xF, 111);
    fw_app_on_frame(&app, &stale);
    EXPECT_EQ(app.repeated, 1u);
    EXPECT_EQ(app.have & 1u, 0u);
    // this cycle's (37 & 0xF = 5) is taken
    hal_can_frame_t fresh = fb(37 & 0xF, 222);
    fw_app_on_frame(&app, &fresh);
    EXPECT_EQ(app.have & 1u, 1u);
    EXPECT_EQ(app.in.enc[0], 222);
    // a second one in the same cycle changes nothing
    hal_can_frame_t again = fb(37 & 0xF, 333);
    fw_app_on_frame(&app, &again);
    EXPECT_EQ(app.repeated, 2u);
    EXPECT_EQ(app.in.enc[0], 222);
}

TEST(E2e, the_drive_commands_crc_is_sae_j1850_over_the_data_id_the_sync_and_the_payload)
{
    // the standard check value of CRC-8/SAE-J1850 (AUTOSAR E2E profile 1's CRC)
    const uint8_t check[] = {'1', '2', '3', '4', '5', '6', '7', '8', '9'};
    EXPECT_EQ(tandem_e2e_crc8(check, sizeof check), 0x4B);
    // over 0x02 0x00 (the data id), the SYNC counter, bytes 0-4: the same as the CRC of the 8 bytes in a row
    const uint8_t data[5] = {0x10, 0x27, 0xF0, 0xD8, 0x53};
    const uint8_t row[8] = {0x02, 0x00, 37, 0x10, 0x27, 0xF0, 0xD8, 0x53};
    EXPECT_EQ(tandem_e2e_drive_cmd(data, 37), tandem_e2e_crc8(row, sizeof row));
    EXPECT_NE(tandem_e2e_drive_cmd(data, 37), tandem_e2e_drive_cmd(data, 38));  // another cycle's fails
}
