/* hal_time_us on Linux: the monotonic clock. */
#define _POSIX_C_SOURCE 200809L
#include <time.h>

#include "hal_can.h"

uint32_t hal_time_us(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (uint32_t)((uint64_t)ts.tv_sec * 1000000u + (uint64_t)ts.tv_nsec / 1000u);
}
