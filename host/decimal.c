#include "decimal.h"

#include <ctype.h>
#include <stdio.h>
#include <stdlib.h>

int decimal_parse(const char *s, int32_t *mantissa, int8_t *exp10)
{
    while (isspace((unsigned char)*s)) {
        ++s;
    }
    int neg = 0;
    if (*s == '+' || *s == '-') {
        neg = *s == '-';
        ++s;
    }
    int64_t m = 0;
    int e = 0, digits = 0, frac = 0;
    for (; *s; ++s) {
        if (isdigit((unsigned char)*s)) {
            if (m > 214748364) {
                /* more digits than an int32 carries: drop trailing integer digits only if zero-free */
                if (frac) {
                    continue; /* excess fraction digits are dropped (truncation) */
                }
                return 0;
            }
            m = m * 10 + (*s - '0');
            if (frac) {
                --e;
            }
            ++digits;
        } else if (*s == '.' && !frac) {
            frac = 1;
        } else {
            break;
        }
    }
    if (!digits) {
        return 0;
    }
    if (*s == 'e' || *s == 'E') {
        char *end;
        long x = strtol(s + 1, &end, 10);
        if (end == s + 1 || x < -60 || x > 60) {
            return 0;
        }
        e += (int)x;
        s = end;
    }
    while (isspace((unsigned char)*s)) {
        ++s;
    }
    if (*s || m > INT32_MAX || e < -100 || e > 100) {
        return 0;
    }
    /* normalise: strip trailing zeros of the mantissa */
    while (m != 0 && m % 10 == 0 && e < 100) {
        m /= 10;
        ++e;
    }
    if (e < -127 || e > 127) {
        return 0;
    }
    *mantissa = (int32_t)(neg ? -m : m);
    *exp10 = (int8_t)e;
    return 1;
}

int decimal_format(int32_t mantissa, int8_t exp10, char *out, size_t n)
{
    char digits[16];
    const long long mag = mantissa < 0 ? -(long long)mantissa : (long long)mantissa;
    const int nd = snprintf(digits, sizeof digits, "%lld", mag);
    const char *sign = mantissa < 0 ? "-" : "";
    int w;
    if (exp10 > 0 && nd + exp10 > 9) {  /* more digits than decimal_parse's mantissa takes: "8e9" */
        w = snprintf(out, n, "%s%se%d", sign, digits, exp10);
        return w > 0 && (size_t)w < n;
    }
    if (exp10 >= 0) {
        w = snprintf(out, n, "%s%s%.*s", sign, digits, mantissa == 0 ? 0 : exp10, "000000000");
        return w > 0 && (size_t)w < n;
    }
    const int frac = -exp10;
    if (nd > frac) {
        w = snprintf(out, n, "%s%.*s.%s", sign, nd - frac, digits, digits + nd - frac);
    } else {
        w = snprintf(out, n, "%s0.%.*s%s", sign, frac - nd, "00000000000000000000000000000000000000", digits);
    }
    return w > 0 && (size_t)w < n && frac <= 38;
}
