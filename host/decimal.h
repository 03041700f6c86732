/* decimal.h - exact decimal text <-> mantissa * 10^exp10, the form parameter
 * values take on the wire and in parameter files. */
#ifndef TANDEM_DECIMAL_H
#define TANDEM_DECIMAL_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Parse "-12.5e-3" exactly; 1 on success, 0 for anything that is not a plain
 * decimal number or whose digits do not fit an int32 mantissa. */
int decimal_parse(const char *s, int32_t *mantissa, int8_t *exp10);

/* mantissa * 10^exp10 as plain decimal text ("-0.0125", "1200"; "8e9" past nine digits before the point),
 * which decimal_parse reads back to the same value, into out (n bytes); 1 on success, 0 where it does not
 * fit. */
int decimal_format(int32_t mantissa, int8_t exp10, char *out, size_t n);

#ifdef __cplusplus
}
#endif

#endif
