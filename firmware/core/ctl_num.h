/* ctl_num.h - the one numeric type of the control core: float or fixed point
 * on the target, and a double reference on the host.
 *
 * CTL_FIXED=0: num_t is IEEE single precision (float). Compiled with
 *   -Wdouble-promotion -Werror, so no double arithmetic sneaks in.
 * CTL_DOUBLE=1 (host only): num_t is double, a reference for the other two
 *   and the numeric type of host-side users of the core (the planar simulation).
 * CTL_FIXED=1: num_t is Q31.32 in an int64_t ("q32"): 31 integer bits,
 *   32 fraction bits, range +-2.1e9, resolution 2.3e-10. Every operation below
 *   saturates at the range ends instead of wrapping. A product takes four
 *   32x32->64 partial products (no __int128, so it builds for any 32-bit MCU);
 *   the accumulator is that 128-bit sum, rounded to nearest once. num_div is
 *   a shift-subtract loop used only when a configuration is built. In the
 *   1 kHz step the only divisions are the three int64 ones of num_from_decimal
 *   that turn sensor micrometres into metres exactly (a libgcc helper on a
 *   32-bit MCU; multiplying by a rounded 1e-6 would be 1.2 um off at 0.15 m).
 *
 * The core code is written once against these helpers; tests hold the fixed
 * build against the float build.
 *
 * Each function, fixed build (the float build rounds as IEEE arithmetic does,
 * to nearest, and does not saturate: its users clamp; costs on a 32-bit MCU):
 *   function           rounding                 saturation                 cost
 *   num_add, num_sub   exact                    at NUM_MIN / NUM_MAX       2 compares, 1 add
 *   num_neg            exact                    INT64_MIN -> NUM_MAX       1 negate
 *   num_mul            to nearest, once         beyond +-2^31              4 32x32 multiplies
 *   num_div            toward zero              beyond +-2^31; x/0 = rail  1-4 64-bit divisions
 *   num_div_int        toward zero              none needed                1 64-bit division
 *   num_from_int       exact                    INT32_MIN -> NUM_MIN       1 shift
 *   num_ratio          to nearest               none needed                1 64-bit division
 *   num_from_decimal   to nearest               beyond +-2^31              1 64-bit division
 *   num_to_int         halves away from zero    at the int32 rails         1 shift
 *   num_to_nano        toward zero              at +-9e18                  2 multiplies
 *   num_to_decimal     halves away from zero    at the int32 rails         1 num_mul
 *   num_sqrt           from above, last bit     0 for v <= 0               <= 60 num_div (configuration)
 *   num_exp_neg        16-term series           x in [0, 4]                ~30 num_mul (configuration)
 * No input makes INT64_MIN: NUM_MIN = -INT64_MAX, so every value negates.
 */
#ifndef CTL_NUM_H
#define CTL_NUM_H

#include <stdbool.h>
#include <stdint.h>

#ifndef CTL_FIXED
#define CTL_FIXED 0
#endif

#if CTL_FIXED
typedef int64_t num_t;
#define NUM_FRAC_BITS 32
#define NUM_MAX INT64_MAX
#define NUM_MIN (-INT64_MAX)

/* magnitude and sign to num, saturating. */
static inline num_t num_sat_(uint64_t mag, bool neg)
{
    if (mag > (uint64_t)INT64_MAX) {
        return neg ? NUM_MIN : NUM_MAX;
    }
    return neg ? -(num_t)mag : (num_t)mag;
}

/* |a| as an unsigned magnitude, defined for every int64 (INT64_MIN too). */
static inline uint64_t num_mag_(num_t a) { return a < 0 ? (uint64_t)0 - (uint64_t)a : (uint64_t)a; }

/* a + b, saturating. */
static inline num_t num_add(num_t a, num_t b)
{
    if (b > 0 && a > NUM_MAX - b) {
        return NUM_MAX;
    }
    if (b < 0 && a < NUM_MIN - b) {
        return NUM_MIN;
    }
    return a + b;
}

/* -a; INT64_MIN, outside the range (NUM_MIN = -INT64_MAX) and made by no
 * constructor, would give NUM_MAX. */
static inline num_t num_neg(num_t a) { return a == INT64_MIN ? NUM_MAX : -a; }

/* a - b, saturating. */
static inline num_t num_sub(num_t a, num_t b) { return num_add(a, num_neg(b)); }

/* a * b in Q31.32: 128-bit accumulator from four partial products, rounded to
 * nearest, saturating. On a Cortex-M0/M0+ (ARMv6-M: a 32x32->32 multiply
 * only) each 64-bit partial product is a library call, and inlined at every
 * product the node's code doubled: out of line there, the M0+ image is 63 KB
 * where it was 126 KB (BENCHMARKS.md). */
#if defined(__ARM_ARCH_6M__)
static __attribute__((noinline)) num_t num_mul(num_t a, num_t b)
#else
static inline num_t num_mul(num_t a, num_t b)
#endif
{
    bool neg = (a < 0) != (b < 0);
    uint64_t ua = num_mag_(a), ub = num_mag_(b);
    uint64_t a_hi = ua >> 32, a_lo = ua & 0xFFFFFFFFu;
    uint64_t b_hi = ub >> 32, b_lo = ub & 0xFFFFFFFFu;
    uint64_t ll = a_lo * b_lo;
    uint64_t lh = a_lo * b_hi;
    uint64_t hl = a_hi * b_lo;
    uint64_t hh = a_hi * b_hi;
    /* 128-bit product = hh<<64 + (lh+hl)<<32 + ll; we want it >> 32, rounded */
    uint64_t mid = (ll >> 32) + (lh & 0xFFFFFFFFu) + (hl & 0xFFFFFFFFu);
    uint64_t round = (ll >> 31) & 1u; /* bit 31 of the discarded part */
    uint64_t res_lo32 = (mid & 0xFFFFFFFFu);
    uint64_t carry = mid >> 32;
    uint64_t res_hi = hh + (lh >> 32) + (hl >> 32) + carry; /* bits 64..127 */
    if (res_hi >> 31) {
        return neg ? NUM_MIN : NUM_MAX;
    }
    uint64_t mag = (res_hi << 32) | res_lo32;
    mag += round;
    return num_sat_(mag, neg);
}

/* a / b in Q31.32, truncated toward zero, saturating; b == 0 gives the
 * saturated value with the sign of a. Exact: |a| 2^32 / |b| (96 bits by 64)
 * as the integer part of |a| / |b| and then the 32 fraction bits in as few
 * 64-bit divisions as the divisor's length allows (one for |b| < 1, four
 * for |b| below 2^24). Configuration time only. */
static inline num_t num_div(num_t a, num_t b)
{
    bool neg = (a < 0) != (b < 0);
    uint64_t ua = num_mag_(a), ub = num_mag_(b);
    if (ub == 0) {
        return neg ? NUM_MIN : NUM_MAX;
    }
    uint64_t q = ua / ub, r = ua % ub;
    if (q >> 31) {
        return neg ? NUM_MIN : NUM_MAX; /* |a / b| >= 2^31 */
    }
    int len = 0; /* the bit length of ub: r < ub, so r << (64 - len) cannot overflow */
    for (uint64_t t = ub; t; t >>= 1) {
        ++len;
    }
    for (int left = 32; left > 0;) {
        const int c = left < 64 - len ? left : 64 - len;
        const uint64_t n = r << c;
        q = (q << c) | (n / ub);
        r = n % ub;
        left -= c;
    }
    return num_sat_(q, neg);
}

/* a / k for an integer k != 0: num_div(a, num_from_int(k)) in one machine
 * division (both truncate toward zero) */
static inline num_t num_div_int(num_t a, int32_t k) { return k == -1 ? num_neg(a) : a / k; }

/* integer n as num; exact, except that INT32_MIN (whose product is INT64_MIN,
 * outside the symmetric range) saturates to NUM_MIN. Cost: a shift. */
static inline num_t num_from_int(int32_t n) { return n == INT32_MIN ? NUM_MIN : (num_t)n * ((num_t)1 << 32); }

/* n / d, exact to the last bit (d > 0). */
static inline num_t num_ratio(int32_t n, int32_t d)
{
    if (d == -1) {
        return num_neg(num_from_int(n));
    }
    int64_t num = (int64_t)n * ((int64_t)1 << 32);
    int64_t q = num / d;
    int64_t rem = num % d;
    if (2 * (rem < 0 ? -rem : rem) >= (d < 0 ? -(int64_t)d : d)) {
        q += ((num < 0) != (d < 0)) ? -1 : 1;
    }
    return q;
}

/* value v given in units of 10^e (decimal, as carried on the wire and in
 * parameter files), rounded to nearest; saturates. */
static inline num_t num_from_decimal(int32_t mantissa, int8_t exp10)
{
    int64_t m = mantissa;
    if (exp10 >= 0) {
        int64_t scaled = m;
        for (int i = 0; i < exp10; ++i) {
            if (scaled > INT32_MAX / 10 || scaled < INT32_MIN / 10) {
                return m < 0 ? NUM_MIN : NUM_MAX;
            }
            scaled *= 10;
        }
        return scaled <= INT32_MIN ? NUM_MIN : (num_t)scaled * ((num_t)1 << 32);
    }
    int64_t den = 1;
    for (int i = 0; i < -exp10 && i < 18; ++i) {
        den *= 10;
    }
    /* (m << 32) / den, rounded: |m| <= 2^31 so m << 32 fits (INT32_MIN gives INT64_MIN, and den >= 10
     * brings it inside the range) */
    int64_t num = m * ((int64_t)1 << 32);
    int64_t q = num / den;
    int64_t rem = num % den;
    if (2 * (rem < 0 ? -rem : rem) >= den) {
        q += (num < 0) ? -1 : 1;
    }
    return q;
}

/* trunc(v * 10^9) as int64 (nano-units), for telemetry; saturates. */
static inline int64_t num_to_nano(num_t v)
{
    bool neg = v < 0;
    uint64_t u = num_mag_(v);
    uint64_t ip = u >> 32, fp = u & 0xFFFFFFFFu;
    if (ip > 9000000000ull) {
        return neg ? -INT64_MAX : INT64_MAX;
    }
    uint64_t r = ip * 1000000000ull + ((fp * 1000000000ull) >> 32);
    return neg ? -(int64_t)r : (int64_t)r;
}

/* round(v) as int32 (halves away from zero), saturating at the int32 rails:
 * NUM_MAX gives INT32_MAX (the rounding add used to overflow there). */
static inline int32_t num_to_int(num_t v)
{
    const uint64_t mag = v >= 0 ? (uint64_t)v : v == INT64_MIN ? (uint64_t)INT64_MAX : (uint64_t)(-v);
    const int64_t rounded = (int64_t)((mag >> 32) + ((mag >> 31) & 1u)); /* <= 2^31 */
    const int64_t r = v >= 0 ? rounded : -rounded;
    if (r > INT32_MAX) {
        return INT32_MAX;
    }
    if (r < INT32_MIN) {
        return INT32_MIN;
    }
    return (int32_t)r;
}

#else /* float build (and, for host reference use, CTL_DOUBLE) */

#if CTL_DOUBLE
typedef double num_t;
#else
typedef float num_t;
#endif

static inline num_t num_add(num_t a, num_t b) { return a + b; }
static inline num_t num_sub(num_t a, num_t b) { return a - b; }
static inline num_t num_neg(num_t a) { return -a; }
static inline num_t num_mul(num_t a, num_t b) { return a * b; }
static inline num_t num_div(num_t a, num_t b) { return a / b; }
static inline num_t num_div_int(num_t a, int32_t k) { return a / (num_t)k; }
static inline num_t num_from_int(int32_t n) { return (num_t)n; }
static inline num_t num_ratio(int32_t n, int32_t d) { return (num_t)n / (num_t)d; }

static inline num_t num_from_decimal(int32_t mantissa, int8_t exp10)
{
    num_t v = (num_t)mantissa;
    for (int i = 0; i < exp10; ++i) {
        v *= (num_t)10;
    }
    for (int i = 0; i < -exp10; ++i) {
        v /= (num_t)10;
    }
    return v;
}

static inline int64_t num_to_nano(num_t v)
{
    /* saturating as the fixed build does (beyond 9e9 units, and infinities); NaN is 0 (found by
     * fuzz_frames_float: a float-to-int64 conversion out of range is undefined) */
    if (!(v == v)) {
        return 0;
    }
    if (v >= (num_t)9.0e9 || v <= (num_t)-9.0e9) {
        return v > (num_t)0 ? INT64_MAX : -INT64_MAX;
    }
    /* split to keep float's 24-bit mantissa from dropping the small part */
    num_t ip = (num_t)(int64_t)v;
    num_t fp = v - ip;
    return (int64_t)ip * 1000000000ll + (int64_t)(fp * (num_t)1.0e9);
}

static inline int32_t num_to_int(num_t v)
{
    if (!(v == v)) {
        return 0; /* NaN */
    }
    if (v >= (num_t)2147483647.0) {
        return INT32_MAX;
    }
    if (v <= (num_t)-2147483648.0) {
        return INT32_MIN;
    }
    return (int32_t)(v >= (num_t)0 ? v + (num_t)0.5 : v - (num_t)0.5);
}
#endif

/* helpers common to both builds */
static inline num_t num_zero(void) { return num_from_int(0); }
static inline num_t num_one(void) { return num_from_int(1); }
static inline num_t num_abs(num_t a) { return a < num_zero() ? num_neg(a) : a; }
static inline num_t num_min(num_t a, num_t b) { return a < b ? a : b; }
static inline num_t num_max(num_t a, num_t b) { return a > b ? a : b; }
static inline num_t num_clamp(num_t v, num_t lo, num_t hi) { return num_min(num_max(v, lo), hi); }
static inline num_t num_mul3(num_t a, num_t b, num_t c) { return num_mul(num_mul(a, b), c); }
/* a*b + c*d */
static inline num_t num_mac2(num_t a, num_t b, num_t c, num_t d) { return num_add(num_mul(a, b), num_mul(c, d)); }

/* v as a wire integer in units of 10^exp10 (-9 <= exp10 <= 0, the form the
 * DBC's power-of-ten scalings give): round(v * 10^-exp10), saturating at the
 * int32 rails. The inverse is num_from_decimal. */
static inline int32_t num_to_decimal(num_t v, int8_t exp10)
{
    int32_t scale = 1;
    for (int i = 0; i < -exp10 && i < 9; ++i) {
        scale *= 10;
    }
    return num_to_int(num_mul(v, num_from_int(scale)));
}

/* sqrt(v) (0 for v <= 0 or NaN) by Newton's method from above, to the last
 * bit the iteration can resolve; configuration time only. It starts at a
 * power of two above the root and below twice it, from where it takes a
 * handful of steps (a start at v itself took dozens on large gains). */
static inline num_t num_sqrt(num_t v)
{
    if (!(v > num_zero())) {
        return num_zero();
    }
#if CTL_FIXED
    /* v = raw / 2^32 < 2^(b - 32), b the bit length of raw (1..63): sqrt(v) < 2^e, e = ceil((b - 32) / 2) */
    int b = 0;
    for (uint64_t raw = (uint64_t)v; raw; raw >>= 1) {
        ++b;
    }
    const int x = b - 32;
    const int e = x >= 0 ? (x + 1) / 2 : -((-x) / 2); /* -15..16 */
    num_t r = (num_t)((uint64_t)1 << (32 + e));
#else
    /* up from 1 until r^2 >= v, then down while r^2 > 4 v: sqrt(v) <= r <= 2 sqrt(v) (an infinite v gives the
     * largest finite power of two whose square overflows) */
    num_t r = num_one();
    while (r * r < v) {
        r += r;
    }
    while (r * r > 4 * v) {
        r *= (num_t)0.5;
    }
#endif
    for (int k = 0; k < 60; ++k) {
        num_t next = num_mul(num_add(r, num_div(v, r)), num_ratio(1, 2));
        if (!(next < r)) {
            break;
        }
        r = next;
    }
    return r;
}

/* e^{-x} for 0 <= x <= 4 by 16-term series with range halving; configuration
 * time only (observer poles). */
static inline num_t num_exp_neg(num_t x)
{
    int halvings = 0;
    num_t y = x;
    while (y > num_ratio(1, 4) && halvings < 8) {
        y = num_mul(y, num_ratio(1, 2));
        ++halvings;
    }
    num_t term = num_one(), sum = num_one();
    for (int k = 1; k <= 16; ++k) {
        term = num_div_int(num_mul(term, num_neg(y)), k);
        sum = num_add(sum, term);
    }
    for (int i = 0; i < halvings; ++i) {
        sum = num_mul(sum, sum);
    }
    return sum;
}

#endif
