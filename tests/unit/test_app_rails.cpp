// HOST_CMD with every field at its rails, into the controller node of this
// build (float and fixed run the same cases): every command is answered, and
// what no testbed can mean (a distance beyond the 0.5 m travel of the schema,
// a parameter beyond every range of params.csv, a mode that does not exist)
// is refused, with nothing moved or written. Before, a STEP of mantissa
// 0x80000000 went through in the fixed build (its value wrapped to INT64_MIN)
// and was refused in the float build. Also run under ASan/UBSan.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <vector>

extern "C" {
#include "fw_app.h"
#include "tandem_proto.h"
}

#include "app_auth.hpp"

namespace {
std::vector<hal_can_frame_t> g_sent;
void capture(void *, const hal_can_frame_t *f) { g_sent.push_back(*f); }

struct Case {
    uint8_t opcode, index;
    int8_t exp10;
    int32_t mantissa;
};

// a fresh node in mode m
void fresh(fw_app_t &app, ctl_mode_t m)
{
    static const fw_hooks_t hooks = app_auth::hooks(capture);
    fw_app_init(&app, &hooks, nullptr);
    app.st.mode = m;
}

// the replies to one command
std::vector<tandem_proto_host_reply_t> send(const Case &c, fw_app_t &app)
{
    g_sent.clear();
    struct tandem_proto_host_cmd_t cmd = {c.opcode, 5, c.index, c.exp10, c.mantissa, 16};  // ctl.host_node
    app_auth::send(app, cmd, 1);  // authenticated: these cases are about what a host may ask
    return app_auth::replies(g_sent);
}
}  // namespace

TEST(HostCmdRails, every_field_at_its_rails_is_answered_and_nothing_no_testbed_can_mean_is_taken)
{
    const uint8_t ops[] = {0, 1, 2, 3, 4, 5, 6, 15};
    const uint8_t idx[] = {0, (uint8_t)ctl_param_find("ctl.f_in"), 255};
    const int8_t exps[] = {-128, -9, 0, 9, 127};
    const int32_t mants[] = {INT32_MIN, INT32_MIN + 1, -1, 0, 1, INT32_MAX};
    static fw_app_t app;
    int cases = 0;
    for (ctl_mode_t mode : {CTL_MODE_IDLE, CTL_MODE_HOLD}) {
        for (uint8_t op : ops) {
            for (uint8_t ix : idx) {
                for (int8_t e : exps) {
                    for (int32_t m : mants) {
                        const Case c{op, ix, e, m};
                        const double v = (double)m * std::pow(10.0, (double)e);  // the value the wire means
                        fresh(app, mode);
                        const auto before = app.params;
                        const auto r = send(c, app);
                        ++cases;
                        if (r.empty() && (op == 4 || op == 5)) {
                            // a move taken into its grasp check (answered when the check is through): only one
                            // a testbed can mean
                            EXPECT_TRUE(app.st.job.active);
                            EXPECT_LE(std::fabs(v), 1.0) << "a move of " << v << " m checked (op " << +op << ")";
                            continue;
                        }
                        ASSERT_FALSE(r.empty()) << "no reply: op " << +op << " index " << +ix << " e " << +e << " m " << m;
                        EXPECT_EQ(r[0].seq, 5);
                        EXPECT_EQ(r[0].opcode, op);
                        const bool ok = r[0].status == TANDEM_PROTO_HOST_REPLY_STATUS_OK_CHOICE;
                        const bool extreme = std::fabs(v) > 1e9;  // beyond every range of params.csv
                        if (op == 1 && extreme) {
                            EXPECT_FALSE(ok) << "a write of " << v << " to parameter " << +ix;
                            EXPECT_EQ(0, std::memcmp(&before, &app.params, sizeof before)) << v;
                        }
                        if ((op == 4 || op == 5 || op == 6) && std::fabs(v) > 1.0) {  // travel: 0.5 m at most
                            EXPECT_FALSE(ok) << "a move of " << v << " m (op " << +op << ")";
                            EXPECT_EQ(app.st.mode, mode);
                            EXPECT_FALSE(app.st.job.active);
                        }
                        if (op == 3 && (m < 0 || m > CTL_MODE_SAFE_HOLD || e != 0)) {
                            EXPECT_FALSE(ok) << "mode " << m << "e" << +e;
                        }
                        if (op == 0 || op == 15) {
                            EXPECT_EQ(r[0].status, TANDEM_PROTO_HOST_REPLY_STATUS_UNKNOWN_OPCODE_CHOICE);
                        }
                    }
                }
            }
        }
    }
    EXPECT_EQ(cases, 2 * 8 * 3 * 5 * 6);
}
