// The node's end of the authenticated host traffic (docs/protocol.md "Authenticated host traffic";
// firmware/proto/tandem_mac.h): a HOST_CMD is taken only with a HOST_CMD_MAC that checks under the node's
// key and session and a freshness above the last taken; every reply and heartbeat is followed by its MAC
// frame; a node without a key takes nothing. The sender's side is app_auth.hpp, the MAC tandem_mac.c
// (tested against RFC 4493 in test_mac.cpp). Both numeric builds.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <vector>

extern "C" {
#include "fw_app.h"
#include "tandem_proto.h"
#include "tandem_proto_meta.h"
}

#include "app_auth.hpp"

namespace {
std::vector<hal_can_frame_t> g_out;
void capture(void *, const hal_can_frame_t *f) { g_out.push_back(*f); }

const uint8_t kHost = 16;  // params.csv: ctl.host_node
const int kKpmd = ctl_param_find("ctl.kpmd");

// a write of ctl.kpmd = v (a value params.csv allows)
tandem_proto_host_cmd_t write_kpmd(int32_t v, uint8_t seq = 1)
{
    return {TANDEM_PROTO_HOST_CMD_OPCODE_PARAM_WRITE_CHOICE, seq, (uint8_t)kKpmd, 0, v, kHost};
}

double kpmd(const fw_app_t &app) { return (double)num_to_nano(app.params.v[kKpmd]) * 1e-9; }  // either build

// a node with the test key, its boot-up output dropped
void keyed(fw_app_t &app)
{
    static const fw_hooks_t h = app_auth::hooks(capture);
    fw_app_init(&app, &h, nullptr);
    g_out.clear();
}

// whether frame k of the output is followed by its MAC frame (the next frame of mac_id after it), authentic
// under the test key and session
bool authenticated(size_t k, uint32_t mac_id, uint32_t *fresh)
{
    size_t j = k + 1;
    while (j < g_out.size() && g_out[j].id != mac_id) {
        ++j;
    }
    if (j >= g_out.size()) {
        return false;
    }
    tandem_proto_host_cmd_mac_t m;
    tandem_proto_host_cmd_mac_unpack(&m, g_out[j].data, 8);
    *fresh = m.fresh;
    const hal_can_frame_t want = app_auth::mac_frame(g_out[k], mac_id, m.fresh);
    return std::equal(want.data, want.data + 8, g_out[j].data);
}
}  // namespace

TEST(HostAuth, a_command_with_its_mac_is_taken_and_its_reply_carries_one_bound_to_its_freshness)
{
    static fw_app_t app;
    keyed(app);
    app_auth::send(app, write_kpmd(800), 7);
    EXPECT_DOUBLE_EQ(kpmd(app), 800.0);
    ASSERT_EQ(app_auth::replies(g_out).size(), 1u);
    EXPECT_EQ(app_auth::replies(g_out)[0].status, TANDEM_PROTO_HOST_REPLY_STATUS_OK_CHOICE);
    uint32_t fresh = 0;
    ASSERT_TRUE(authenticated(0, TANDEM_PROTO_HOST_REPLY_MAC_FRAME_ID, &fresh));
    EXPECT_EQ(fresh, 7u);  // the command's: a reply to another request does not check for this one
}

TEST(HostAuth, a_command_without_its_mac_or_with_a_wrong_one_changes_nothing)
{
    static fw_app_t app;
    keyed(app);
    const hal_can_frame_t f = app_auth::cmd_frame(write_kpmd(800));
    fw_app_on_frame(&app, &f);  // no MAC frame follows: nothing is taken, nothing said yet
    EXPECT_TRUE(g_out.empty());
    EXPECT_DOUBLE_EQ(kpmd(app), 900.0);
    // a MAC made with another key (a forger who knows the session and the freshness)
    static const uint8_t other[16] = {1};
    const hal_can_frame_t bad = app_auth::mac_frame(f, TANDEM_PROTO_HOST_CMD_MAC_FRAME_ID, 1, app_auth::kSession, other);
    fw_app_on_frame(&app, &f);
    fw_app_on_frame(&app, &bad);
    EXPECT_DOUBLE_EQ(kpmd(app), 900.0);
    const auto r = app_auth::replies(g_out);
    ASSERT_EQ(r.size(), 2u);
    EXPECT_EQ(r[0].status, TANDEM_PROTO_HOST_REPLY_STATUS_NOT_AUTHENTICATED_CHOICE);
    EXPECT_EQ((uint32_t)r[0].mantissa, app_auth::kSession);  // what a keyed host needs to make its MAC
    EXPECT_EQ(app.unauthenticated, 2u);  // both waiting: a MAC that checks for none refuses every one
    EXPECT_EQ(app.cmd_count, 0u);
}

TEST(HostAuth, a_forged_command_sent_between_a_command_and_its_mac_does_not_cost_the_host_its_command)
{
    static fw_app_t app;
    keyed(app);
    const hal_can_frame_t mine = app_auth::cmd_frame(write_kpmd(800));
    const hal_can_frame_t forged = app_auth::cmd_frame(write_kpmd(0, 9));  // out of range: never taken either
    const hal_can_frame_t mac = app_auth::mac_frame(mine, TANDEM_PROTO_HOST_CMD_MAC_FRAME_ID, 1);
    fw_app_on_frame(&app, &mine);
    fw_app_on_frame(&app, &forged);  // it wins arbitration over the MAC frame (a lower id)
    fw_app_on_frame(&app, &mac);
    EXPECT_DOUBLE_EQ(kpmd(app), 800.0);
    const auto r = app_auth::replies(g_out);
    ASSERT_EQ(r.size(), 1u);
    EXPECT_EQ(r[0].status, TANDEM_PROTO_HOST_REPLY_STATUS_OK_CHOICE);
    EXPECT_EQ(r[0].seq, 1);
}

TEST(HostAuth, a_command_made_for_another_session_is_not_taken)
{
    // a frame recorded before the node restarted (it drew another session)
    static fw_app_t app;
    keyed(app);
    const hal_can_frame_t f = app_auth::cmd_frame(write_kpmd(800));
    const hal_can_frame_t m = app_auth::mac_frame(f, TANDEM_PROTO_HOST_CMD_MAC_FRAME_ID, 1, app_auth::kSession + 1);
    fw_app_on_frame(&app, &f);
    fw_app_on_frame(&app, &m);
    EXPECT_DOUBLE_EQ(kpmd(app), 900.0);
    EXPECT_EQ(app_auth::replies(g_out).at(0).status, TANDEM_PROTO_HOST_REPLY_STATUS_NOT_AUTHENTICATED_CHOICE);
}

TEST(HostAuth, a_replayed_command_is_stale_and_says_the_last_freshness_taken)
{
    static fw_app_t app;
    keyed(app);
    app_auth::send(app, write_kpmd(800), 5);
    app_auth::send(app, write_kpmd(700, 2), 9);
    ASSERT_DOUBLE_EQ(kpmd(app), 700.0);
    g_out.clear();
    app_auth::send(app, write_kpmd(800), 5);  // the first, recorded and sent again
    EXPECT_DOUBLE_EQ(kpmd(app), 700.0);
    const auto r = app_auth::replies(g_out);
    ASSERT_EQ(r.size(), 1u);
    EXPECT_EQ(r[0].status, TANDEM_PROTO_HOST_REPLY_STATUS_STALE_CHOICE);
    EXPECT_EQ(r[0].mantissa, 9);
    app_auth::send(app, write_kpmd(800, 3), 9);  // equal is not above
    EXPECT_DOUBLE_EQ(kpmd(app), 700.0);
    app_auth::send(app, write_kpmd(800, 4), 10);
    EXPECT_DOUBLE_EQ(kpmd(app), 800.0);
}

TEST(HostAuth, a_node_without_a_key_takes_no_command_and_sends_no_mac)
{
    static fw_app_t app;
    fw_hooks_t h{};
    h.send = capture;
    g_out.clear();
    fw_app_init(&app, &h, nullptr);
    ASSERT_EQ(g_out.size(), 1u);  // the boot-up heartbeat alone, no HB_CTRL_MAC
    EXPECT_EQ(g_out[0].id, TANDEM_PROTO_HB_CTRL_FRAME_ID);
    g_out.clear();
    app_auth::send(app, write_kpmd(800), 1);
    EXPECT_DOUBLE_EQ(kpmd(app), 900.0);
    ASSERT_EQ(g_out.size(), 1u);
    EXPECT_EQ(app_auth::replies(g_out).at(0).status, TANDEM_PROTO_HOST_REPLY_STATUS_NO_KEY_CHOICE);
}

TEST(HostAuth, heartbeats_carry_a_mac_with_a_rising_counter)
{
    static fw_app_t app;
    static const fw_hooks_t h = app_auth::hooks(capture);
    g_out.clear();
    fw_app_init(&app, &h, nullptr);
    ASSERT_EQ(g_out.size(), 2u);
    uint32_t first = 0, second = 0;
    ASSERT_TRUE(authenticated(0, TANDEM_PROTO_HB_CTRL_MAC_FRAME_ID, &first));
    // the heartbeat's period later, another
    uint8_t buf[8];
    g_out.clear();
    for (int c = 0; c < 2 * (int)(TANDEM_PROTO_HB_CTRL_CYCLE_TIME_MS / TANDEM_PROTO_SYNC_CYCLE_TIME_MS); ++c) {
        struct tandem_proto_sync_t sy = {(uint8_t)c};
        hal_can_frame_t s{TANDEM_PROTO_SYNC_FRAME_ID, (uint8_t)tandem_proto_sync_pack(buf, &sy, 8), {}};
        std::copy(buf, buf + 8, s.data);
        fw_app_on_frame(&app, &s);
        fw_app_tick(&app);
    }
    size_t k = 0;
    while (k < g_out.size() && g_out[k].id != TANDEM_PROTO_HB_CTRL_FRAME_ID) {
        ++k;
    }
    ASSERT_LT(k, g_out.size());
    // a periodic heartbeat's MAC frame comes with the next cycle's step, not in its own cycle
    EXPECT_NE(k + 1 < g_out.size() ? g_out[k + 1].id : 0u, (uint32_t)TANDEM_PROTO_HB_CTRL_MAC_FRAME_ID);
    ASSERT_TRUE(authenticated(k, TANDEM_PROTO_HB_CTRL_MAC_FRAME_ID, &second));
    EXPECT_GT(second, first);
}

TEST(NodeUds, theSuppressPositiveResponseBitSilencesOnlyPositiveAnswers)
{
    // ISO 14229-1: with bit 7 of the subfunction set, a positive answer is not sent (3E 80 is the usual
    // keep-alive); a negative one still is
    static fw_app_t app;
    keyed(app);
    auto uds = [&](std::vector<uint8_t> d) {
        hal_can_frame_t f{TANDEM_PROTO_UDS_REQUEST_FRAME_ID, (uint8_t)(d.size() + 1), {}};
        f.data[0] = (uint8_t)d.size();
        std::copy(d.begin(), d.end(), f.data + 1);
        g_out.clear();
        fw_app_on_frame(&app, &f);
        std::vector<std::vector<uint8_t>> got;
        for (const auto &o : g_out)
            if (o.id == TANDEM_PROTO_UDS_RESPONSE_FRAME_ID) got.emplace_back(o.data + 1, o.data + 1 + o.data[0]);
        return got;
    };
    EXPECT_EQ(uds({0x3E, 0x00}), (std::vector<std::vector<uint8_t>>{{0x7E, 0x00}}));
    EXPECT_TRUE(uds({0x3E, 0x80}).empty());
    EXPECT_TRUE(uds({0x10, 0x81}).empty());
    EXPECT_EQ(uds({0x10, 0x01}).size(), 1u);
    EXPECT_EQ(uds({0x31, 0x81}), (std::vector<std::vector<uint8_t>>{{0x7F, 0x31, 0x11}}));  // refused: said
}
