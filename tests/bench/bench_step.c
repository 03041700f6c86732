/* bench_step: cost of one controller step (ctl_ctrl_step, the whole 1 kHz
 * tick: observers, law, servo) in this numeric build. A grasped payload is
 * driven through a move with synthetic sensor readings.
 *   bench_step N   runs N steps and prints ns per step (wall clock) */
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "ctl_ctrl.h"
#include "ctl_request.h"

int main(int argc, char **argv)
{
    long n = argc > 1 ? atol(argv[1]) : 200000;
    static ctl_params_t p;
    static ctl_ctrl_config_t cfg;
    static ctl_ctrl_state_t st;
    ctl_params_defaults(&p);
    ctl_ctrl_configure(&p, num_ratio(1, 1000), &cfg);
    ctl_ctrl_init(&st);
    ctl_inputs_t in = {.fresh_drive = {true, true}, .fresh_sensors = true, .payload_present = true, .enc = {4096, -2731}};
    in.defl[0] = num_from_decimal(10000, -6);
    in.defl[1] = num_from_decimal(-6667, -6);
    ctl_outputs_t out;
    /* grasp: contact on both sides at once, then hold */
    ctl_ctrl_step(&cfg, &st, &in, &out);
    ctl_grasp_report_t rep;
    bool wrong;
    ctl_ctrl_request_mode(&cfg, &st, CTL_MODE_GRASP, &rep, &wrong);
    for (int i = 0; i < 400; ++i) {
        ctl_ctrl_step(&cfg, &st, &in, &out);
    }
    struct timespec t0, t1;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    int32_t acc = 0;
    for (long k = 0; k < n; ++k) {
        if (k % 3000 == 0) {
            st.mode = CTL_MODE_HOLD;
            ctl_ctrl_request_move(&cfg, &st, num_ratio((k / 3000) % 2 ? -1 : 1, 10), false, false, &rep, &wrong);
            while (ctl_ctrl_continue_move(&cfg, &st, &rep) == CTL_MOVE_CHECKING) {
                /* the whole check at once, as before it was sliced: the same work per move */
            }
        }
        /* sensor readings wander a little, as noise would */
        in.defl[0] = num_from_decimal(10000 + (int32_t)(k % 7) - 3, -6);
        in.xm = num_from_decimal((int32_t)(k % 5) - 2, -6);
        in.enc[0] = 4096 + (int32_t)(k % 3);
        ctl_ctrl_step(&cfg, &st, &in, &out);
        acc += num_to_decimal(out.current[0], -3);
    }
    clock_gettime(CLOCK_MONOTONIC, &t1);
    double ns = ((double)(t1.tv_sec - t0.tv_sec) * 1e9 + (double)(t1.tv_nsec - t0.tv_nsec)) / (double)n;
    printf("%s %ld steps %.1f ns/step (checksum %d)\n", CTL_FIXED ? "fixed" : "float", n, ns, (int)(acc & 0xFF));
    return 0;
}
