/* decimal.h - exact decimal text <-> mantissa * 10^exp10, the form parameter
 * values take on the wire and in parameter files. */
#ifndef TANDEM_DECIMAL_H
#define TANDEM_DECIMAL_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Parse "-12.5e-3" exactly; 1 on success, 0 for anything that is not a plain
 * decimal number or whose digits do not fit an int32 mantissa. */
int decimal_parse(const char *s, int32_t *mantissa, int8_t *exp10);

#ifdef __cplusplus
}
#endif

#endif
