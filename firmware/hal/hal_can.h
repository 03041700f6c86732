/* hal_can.h - the CAN seam: one classic frame type and four calls a port provides. */
#ifndef HAL_CAN_H
#define HAL_CAN_H

#include <stdbool.h>
#include <stdint.h>

typedef struct {
    uint32_t id;      /* 11-bit identifier */
    uint8_t dlc;      /* 0..8 */
    uint8_t data[8];
} hal_can_frame_t;

/* Open the port's CAN controller at 1 Mbit/s; false if it cannot. */
bool hal_can_open(void);
/* Queue one frame for transmission; false if the queue is full. */
bool hal_can_send(const hal_can_frame_t *f);
/* Take one received frame if there is one (never blocks). */
bool hal_can_recv(hal_can_frame_t *f);
/* Microseconds since boot (wraps). */
uint32_t hal_time_us(void);

#endif
