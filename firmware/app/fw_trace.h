/* fw_trace.h - the controller's per-cycle trace (host telemetry; on a board it
 * would leave through a debug channel). Plain integers so that any host can
 * read it without the core's numeric type. */
#ifndef FW_TRACE_H
#define FW_TRACE_H

#include <stdint.h>

/* per-cycle trace in nano-units (1e-9 of the SI unit), for the host's telemetry */
#define FW_TRACE_FIELDS(X) \
    X(x_md) X(v_md) X(a_md) X(x_m) X(v_m) X(a_m) X(w_m) \
    X(x1) X(x2) X(v1) X(v2) X(x1d) X(x2d) X(v1d) X(v2d) \
    X(e1) X(e2) X(de1) X(de2) X(f1d) X(f2d) X(fmd) X(f_in) \
    X(u1) X(u2) X(e_m) X(de_m)

typedef struct {
    uint32_t cycle;
    uint8_t mode, fault, sync, flags; /* flags: bit0/1 current saturated axis 1/2 */
    uint32_t unknown_ids, bad_dlcs;
#define FW_TRACE_DECL(n) int64_t n;
    FW_TRACE_FIELDS(FW_TRACE_DECL)
#undef FW_TRACE_DECL
} fw_trace_t;

#endif
