/* an386_board.c - board.h on QEMU's mps2-an386 (Cortex-M4F at 25 MHz): the board the controller's image
 * runs on in the processor-in-the-loop runs (tandem_hil run --controller qemu). Its CAN bus is an emulated
 * link: the CMSDK UART0 carrying SLCAN, the serial-line CAN protocol python-can's slcan interface and
 * slcand speak ("tIIILDD..\r": a classic frame, 11-bit id, its length, its bytes in hex), through a QEMU
 * character device the HIL (or any SLCAN host) holds the other end of. What a real board's controller does
 * and this link does not model: bit timing and arbitration (the host side orders the frames), error frames
 * and bus-off (never), the hardware filter (every frame comes in; the node ignores the others' ids).
 *   - receive: the UART's receive interrupt (IRQ 0) is the node's CAN interrupt (main.c), at the tick's
 *     priority; each complete line is one frame. A host's SLCAN commands get their answers (O, C, S: "\r";
 *     V, N: a version and a serial number); anything else a bell ("\a").
 *   - transmit: a frame's characters straight into the UART (QEMU's takes each at once; a real UART at
 *     1 Mbaud would want a transmit interrupt's queue: 25 characters are 250 us); a UART that stays full is
 *     a frame dropped and counted, never a wait.
 *   - the bus key and the mode: QEMU's semihosting stands in for the flash a board's bootloader keeps the key
 *     in ("pil.key", 32 hex digits, in the directory QEMU runs in) and for a jumper: "pil.lockstep" present,
 *     the cycle's deadline is the bus's (the lock-step HIL's SYNC_END), not the SysTick, so that the emulated
 *     clock, which runs at no fixed rate against the host's, cannot step a cycle before its inputs came.
 *   - the node's cost: in lock-step (QEMU under -icount shift=0: one instruction a virtual nanosecond, 40 a
 *     count of the 25 MHz SysTick) the SysTick counts spent in the node's frame handling (its steps with
 *     them) are summed per cycle (SYNC to SYNC) and written to "pil.cost": first the clock's scale, measured
 *     (counts over a loop of a known number of instructions), then a u32 per cycle, 16 cycles at a time.
 *   - no watchdog (the CMSDK watchdog is not driven), no clock tree (25 MHz from reset). */
#include <stdbool.h>
#include <stdint.h>

#include "board.h"
#include "cortexm_core.h"
#include "semihost.h"
#include "tandem_proto.h"

#define UART0 0x40004000u
#define UART_DATA REG(UART0 + 0x00u)
#define UART_STATE REG(UART0 + 0x04u) /* bit 0: transmit buffer full, bit 1: receive buffer full */
#define UART_CTRL REG(UART0 + 0x08u)  /* bit 0 TX enable, 1 RX enable, 3 RX interrupt enable */
#define UART_INT REG(UART0 + 0x0Cu)   /* read: status; write 1s: clear (bit 1 RX) */
#define UART_BAUDDIV REG(UART0 + 0x10u)
#define UART0_RX_IRQN 0u
#define TX_SPINS 100000u /* how long a full UART is waited for before the frame is dropped */

static uint32_t dropped, malformed;
static bool lockstep, up;
static char line[32];
static uint32_t line_len;
static int32_t cost_fd = -1;
static uint32_t cost_buf[16], cost_n, cycle_counts;
static bool scaled;

/* SysTick counts down from its reload (main.c: one tick a period): the counts from a to b, within a tick */
static uint32_t counts(uint32_t a, uint32_t b) { return (a - b + SYST_RVR + 1u) % (SYST_RVR + 1u); }

/* a cycle ends at its SYNC: its counts are recorded (the first time, the clock's scale first) */
static void cycle_ends(void)
{
    if (!scaled) {
        scaled = true;
        const uint32_t loops = 100000u, c0 = SYST_CVR;
        __asm volatile("1: subs %0, %0, #1\n\tbne 1b" : "+r"((uint32_t){loops}) : : "cc");
        const uint32_t scale[2] = {counts(c0, SYST_CVR), 2u * loops};
        if (sh_write(cost_fd, scale, sizeof scale) != 0) {
            cost_fd = -1;
        }
        cycle_counts = 0;
        return;
    }
    cost_buf[cost_n++] = cycle_counts;
    cycle_counts = 0;
    if (cost_n == sizeof cost_buf / sizeof cost_buf[0]) {
        if (sh_write(cost_fd, cost_buf, sizeof cost_buf) != 0) {
            cost_fd = -1;
        }
        cost_n = 0;
    }
}

static int hexval(char c)
{
    return c >= '0' && c <= '9' ? c - '0' : (c >= 'A' && c <= 'F' ? c - 'A' + 10 : (c >= 'a' && c <= 'f' ? c - 'a' + 10 : -1));
}

static bool put(char c)
{
    for (uint32_t k = 0; UART_STATE & 1u; ++k) {
        if (k == TX_SPINS) {
            return false;
        }
    }
    UART_DATA = (uint8_t)c;
    return true;
}

static void put_text(const char *s)
{
    while (*s && put(*s)) {
        ++s;
    }
}

void board_init(const uint32_t *ids, uint32_t n_ids, bool irq)
{
    (void)ids; /* no hardware filter: the node ignores the ids that are not its own */
    (void)n_ids;
    const int32_t f = sh_open("pil.lockstep", MODE_RB);
    lockstep = f >= 0;
    if (f >= 0) {
        sh_close(f);
        cost_fd = sh_open("pil.cost", MODE_WB);
    }
    UART_BAUDDIV = 16u; /* QEMU's UART moves no byte below 16 */
    UART_INT = 0xFu;
    UART_CTRL = 0x3u | (irq ? 0x8u : 0u);
    up = true;
    if (irq) {
        NVIC_IPR_BYTE(UART0_RX_IRQN) = BOARD_NODE_PRIORITY;
        NVIC_ISER0 = 1u << UART0_RX_IRQN;
    }
}

uint32_t board_core_hz(void) { return 25000000u; }

bool board_tick_is_deadline(void) { return !lockstep; }

/* one SLCAN line: a frame for rx, a command answered, or a bell */
static void take_line(void (*rx)(const hal_can_frame_t *f))
{
    if (line_len == 0) {
        return;
    }
    if (line[0] == 't' && line_len >= 5) {
        hal_can_frame_t f = {0};
        int id = 0;
        for (int k = 1; k <= 3; ++k) {
            const int v = hexval(line[k]);
            id = v < 0 ? -1 : (id < 0 ? -1 : id * 16 + v);
        }
        const int dlc = hexval(line[4]);
        bool ok = id >= 0 && dlc >= 0 && dlc <= 8 && line_len == 5u + 2u * (uint32_t)dlc;
        for (int k = 0; ok && k < dlc; ++k) {
            const int hi = hexval(line[5 + 2 * k]), lo = hexval(line[6 + 2 * k]);
            ok = hi >= 0 && lo >= 0;
            f.data[k] = (uint8_t)(hi * 16 + lo);
        }
        if (ok) {
            f.id = (uint32_t)id;
            f.dlc = (uint8_t)dlc;
            if (cost_fd >= 0 && f.id == TANDEM_PROTO_SYNC_FRAME_ID) {
                cycle_ends();
            }
            const uint32_t c0 = SYST_CVR;
            rx(&f);
            cycle_counts += counts(c0, SYST_CVR);
        } else {
            malformed++;
        }
    } else if (line[0] == 'O' || line[0] == 'C' || line[0] == 'S') {
        put('\r');
    } else if (line[0] == 'V') {
        put_text("V1000\r");
    } else if (line[0] == 'N') {
        put_text("NA386\r");
    } else {
        put('\a');
    }
}

void board_can_poll(void (*rx)(const hal_can_frame_t *f))
{
    UART_INT = 0x2u; /* the receive interrupt taken; a byte that comes meanwhile raises it again */
    while (UART_STATE & 2u) {
        const char c = (char)UART_DATA;
        if (c == '\r') {
            take_line(rx);
            line_len = 0;
        } else if (c != '\n') {
            if (line_len < sizeof line) {
                line[line_len++] = c;
            } else {
                malformed++; /* too long for any frame: dropped up to its end */
            }
        }
    }
}

bool board_can_send(const hal_can_frame_t *f)
{
    if (!up) {
        /* before board_init (the node's boot-up heartbeat): a byte into a disabled UART would stay in its
         * buffer for good (TXFULL never clears), as a controller's frame before its init goes nowhere */
        dropped++;
        return false;
    }
    static const char hex[] = "0123456789ABCDEF";
    char out[32];
    uint32_t n = 0;
    out[n++] = 't';
    out[n++] = hex[(f->id >> 8) & 7u];
    out[n++] = hex[(f->id >> 4) & 15u];
    out[n++] = hex[f->id & 15u];
    const uint8_t dlc = f->dlc > 8 ? 8 : f->dlc;
    out[n++] = hex[dlc];
    for (uint8_t k = 0; k < dlc; ++k) {
        out[n++] = hex[f->data[k] >> 4];
        out[n++] = hex[f->data[k] & 15u];
    }
    out[n++] = '\r';
    for (uint32_t k = 0; k < n; ++k) {
        if (!put(out[k])) {
            dropped++;
            return false;
        }
    }
    return true;
}

uint32_t board_can_dropped(void) { return dropped; }

uint32_t board_can_bus_offs(void) { return 0; }

void board_watchdog_start(uint32_t timeout_ms) { (void)timeout_ms; }

void board_watchdog_kick(void) {}

bool board_bus_key(uint8_t key[16])
{
    char text[32];
    const int32_t f = sh_open("pil.key", MODE_RB);
    if (f < 0) {
        return false;
    }
    const bool whole = sh_read(f, text, sizeof text) == 0;
    sh_close(f);
    for (int k = 0; whole && k < 16; ++k) {
        const int hi = hexval(text[2 * k]), lo = hexval(text[2 * k + 1]);
        if (hi < 0 || lo < 0) {
            return false;
        }
        key[k] = (uint8_t)(hi * 16 + lo);
    }
    return whole;
}

void board_reset(void)
{
    SCB_AIRCR = 0x05FA0004u; /* VECTKEY, SYSRESETREQ */
    for (;;) {
    }
}
