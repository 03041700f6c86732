/* hal_can.h - the classic CAN frame every layer passes around. How frames
 * reach the controller node is port.h's contract: the port calls
 * fw_app_on_frame for each received frame and sends what the node hands to
 * its send hook. */
#ifndef HAL_CAN_H
#define HAL_CAN_H

#include <stdbool.h>
#include <stdint.h>

typedef struct {
    uint32_t id;      /* 11-bit identifier */
    uint8_t dlc;      /* 0..8 */
    uint8_t data[8];
} hal_can_frame_t;

#endif
