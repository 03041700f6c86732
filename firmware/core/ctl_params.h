/* ctl_params.h - the firmware's parameter table (ctl.* and model.*), generated
 * from firmware/params/params.csv: name, unit, default, min, max. Values are
 * carried as decimal mantissa * 10^exp10 on the wire and in files, converted
 * here with integer arithmetic in either numeric build. */
#ifndef CTL_PARAMS_H
#define CTL_PARAMS_H

#include "ctl_num.h"
#include "ctl_params_gen.h"

typedef struct {
    const char *name, *unit;
    int32_t def_m, min_m, max_m;
    int8_t def_e, min_e, max_e;
} ctl_param_info_t;

typedef struct {
    num_t v[CTL_PARAM_COUNT];
    int32_t mant[CTL_PARAM_COUNT]; /* the decimal form last written (for read-back) */
    int8_t exp10[CTL_PARAM_COUNT];
} ctl_params_t;

typedef enum {
    CTL_PARAM_OK = 0,
    CTL_PARAM_UNKNOWN = 1,
    CTL_PARAM_OUT_OF_RANGE = 2,
} ctl_param_status_t;

/* Schema entry for index i, or NULL when i is out of the table. */
const ctl_param_info_t *ctl_param_info(uint32_t i);

/* Index of the parameter called name, or -1. */
int32_t ctl_param_find(const char *name);

/* Every parameter at its schema default. */
void ctl_params_defaults(ctl_params_t *p);

/* Write mantissa * 10^exp10 to parameter i if it lies in [min, max]; on an
 * error nothing changes. */
ctl_param_status_t ctl_params_write(ctl_params_t *p, uint32_t i, int32_t mantissa, int8_t exp10);

#endif
