#include "ctl_params.h"

#include <stddef.h>

static const ctl_param_info_t k_table[CTL_PARAM_COUNT] = {
#define X(id, name, unit, dm, de, lm, le, hm, he) {name, unit, dm, lm, hm, de, le, he},
    CTL_PARAM_TABLE(X)
#undef X
};

const ctl_param_info_t *ctl_param_info(uint32_t i)
{
    return i < CTL_PARAM_COUNT ? &k_table[i] : NULL;
}

static bool str_eq(const char *a, const char *b)
{
    while (*a && *a == *b) {
        ++a;
        ++b;
    }
    return *a == *b;
}

int32_t ctl_param_find(const char *name)
{
    for (uint32_t i = 0; i < CTL_PARAM_COUNT; ++i) {
        if (str_eq(k_table[i].name, name)) {
            return (int32_t)i;
        }
    }
    return -1;
}

/* compare m1*10^e1 with m2*10^e2 exactly in integers: -1, 0, +1 */
static int dec_cmp(int32_t m1, int8_t e1, int32_t m2, int8_t e2)
{
    int64_t a = m1, b = m2;
    int e = e1 - e2;
    /* scale the one with the larger exponent up, stopping before overflow */
    while (e > 0) {
        if (a > INT64_MAX / 10 || a < INT64_MIN / 10) {
            return a > 0 ? 1 : -1;
        }
        a *= 10;
        --e;
    }
    while (e < 0) {
        if (b > INT64_MAX / 10 || b < INT64_MIN / 10) {
            return b > 0 ? -1 : 1;
        }
        b *= 10;
        ++e;
    }
    return (a > b) - (a < b);
}

void ctl_params_defaults(ctl_params_t *p)
{
    for (uint32_t i = 0; i < CTL_PARAM_COUNT; ++i) {
        p->mant[i] = k_table[i].def_m;
        p->exp10[i] = k_table[i].def_e;
        p->v[i] = num_from_decimal(k_table[i].def_m, k_table[i].def_e);
    }
}

ctl_param_status_t ctl_params_write(ctl_params_t *p, uint32_t i, int32_t mantissa, int8_t exp10)
{
    const ctl_param_info_t *info = ctl_param_info(i);
    if (info == NULL) {
        return CTL_PARAM_UNKNOWN;
    }
    if (dec_cmp(mantissa, exp10, info->min_m, info->min_e) < 0 ||
        dec_cmp(mantissa, exp10, info->max_m, info->max_e) > 0) {
        return CTL_PARAM_OUT_OF_RANGE;
    }
    p->mant[i] = mantissa;
    p->exp10[i] = exp10;
    p->v[i] = num_from_decimal(mantissa, exp10);
    return CTL_PARAM_OK;
}
