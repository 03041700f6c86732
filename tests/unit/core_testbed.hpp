// A controller configured from the parameter schema's defaults with some
// values written, and the inputs of a grasp at rest: what the core's unit
// tests start from.
#pragma once

#include <gtest/gtest.h>

#include <initializer_list>
#include <string>
#include <utility>

#include "num_ref.hpp"
extern "C" {
#include "ctl_ctrl.h"
}

namespace {

// parameters at the schema's defaults with the given "name", value pairs written
struct Testbed {
    ctl_params_t p;
    ctl_ctrl_config_t cfg;
    explicit Testbed(std::initializer_list<std::pair<const char *, const char *>> sets = {})
    {
        ctl_params_defaults(&p);
        for (const auto &kv : sets) {
            const int32_t i = ctl_param_find(kv.first);
            EXPECT_GE(i, 0) << kv.first;
            // the value as decimal mantissa and exponent
            const std::string v = kv.second;
            const auto e = v.find('e');
            const std::string m = e == std::string::npos ? v : v.substr(0, e);
            int exp10 = e == std::string::npos ? 0 : std::stoi(v.substr(e + 1));
            std::string digits;
            for (size_t k = 0; k < m.size(); ++k) {
                if (m[k] == '.') {
                    exp10 -= (int)(m.size() - k - 1);
                } else {
                    digits += m[k];
                }
            }
            EXPECT_EQ(ctl_params_write(&p, (uint32_t)i, std::stoi(digits), (int8_t)exp10), CTL_PARAM_OK) << kv.first;
        }
        ctl_ctrl_configure(&p, N(0.001), &cfg);
    }
};

constexpr double kW = 4.7479, kM = 0.6, kFpa = 31.4159;  // W, M, force per amp of the default testbed

// the inputs of a grasp at rest: hands at +-(width/2) beyond zero deflection, springs at F_in = 8 N
inline ctl_inputs_t grasped_at_rest()
{
    ctl_inputs_t in{};
    in.fresh_drive[0] = in.fresh_drive[1] = in.fresh_sensors = in.payload_present = true;
    in.defl[0] = N(8.0 / 800);
    in.defl[1] = N(-8.0 / 1200);
    in.enc[0] = 4096;
    in.enc[1] = -2731;
    return in;
}

// a fresh controller put in HOLD on those inputs and stepped 300 cycles
inline void hold_for_300_cycles(const Testbed &s, ctl_ctrl_state_t &st, const ctl_inputs_t &in, ctl_outputs_t &out)
{
    ctl_ctrl_init(&st);
    ctl_ctrl_step(&s.cfg, &st, &in, &out);
    st.mode = CTL_MODE_HOLD;
    for (int k = 0; k < 300; ++k) {
        ctl_ctrl_step(&s.cfg, &st, &in, &out);
    }
}

}  // namespace
