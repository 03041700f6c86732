/* an386_board.c - board.h on QEMU's mps2-an386 (Cortex-M4F at 25 MHz): the board the controller's image
 * runs on in the processor-in-the-loop runs (tandem_hil run --controller qemu). Its CAN bus is an emulated
 * link carrying SLCAN, the serial-line CAN protocol python-can's slcan interface and slcand speak
 * ("tIIILDD..\r": a classic frame, 11-bit id, its length, its bytes in hex), on either of two carriers:
 *   - the CMSDK UART0 (IRQ 0), through a QEMU character device: what a stock SLCAN host opens. QEMU's UART
 *     moves one byte per pass of its main loop, a cycle's hundred characters about 2 ms: lock-step only;
 *   - the LAN9118 Ethernet controller (IRQ 13, lan9118.c), through a QEMU network backend: SLCAN lines in
 *     raw Ethernet frames of type 0x88B5 (IEEE's local experimental type), broadcast, NUL-padded to
 *     Ethernet's shortest payload; a whole packet lands in the receive FIFO at once, so a cycle's frames
 *     come in one transfer (what the HIL uses, in real time too: qemu_link.cpp). Each frame sent is a packet.
 *   Both interrupts are the node's CAN interrupt (main.c), at the tick's priority. The node answers on the
 *   carrier its host was last heard on (a frame in), on both before.
 * What a real board's controller does and this link does not model: bit timing and arbitration (the host
 * side orders the frames), error frames and bus-off (never), the hardware filter (every frame comes in; the
 * node ignores the others' ids).
 *   - receive: each complete line is one frame. A host's SLCAN commands get their answers (O, C, S: "\r";
 *     V, N: a version and a serial number); anything else a bell ("\a").
 *   - transmit: a frame's characters straight into the UART (QEMU's takes each at once; a real UART at
 *     1 Mbaud would want a transmit interrupt's queue: 25 characters are 250 us), a packet into the LAN9118's
 *     FIFO; a UART that stays full, or a FIFO without room, is a frame dropped and counted, never a wait.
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
#include "lan9118.h"
#include "semihost.h"
#include "slcan.h"
#include "tandem_proto.h"

#define UART0 0x40004000u
#define UART_DATA REG(UART0 + 0x00u)
#define UART_STATE REG(UART0 + 0x04u) /* bit 0: transmit buffer full, bit 1: receive buffer full */
#define UART_CTRL REG(UART0 + 0x08u)  /* bit 0 TX enable, 1 RX enable, 3 RX interrupt enable */
#define UART_INT REG(UART0 + 0x0Cu)   /* read: status; write 1s: clear (bit 1 RX) */
#define UART_BAUDDIV REG(UART0 + 0x10u)
#define UART0_RX_IRQN 0u
#define ETH0 0x40200000u
#define ETH0_IRQN 13u
#define ETH_TYPE 0x88B5u
#define ETH_HEADER 14u
#define ETH_MIN_PAYLOAD 46u
#define NVIC_ICPR0 REG(0xE000E280u)
#define TX_SPINS 100000u /* how long a full UART is waited for before the frame is dropped */

static uint32_t dropped, malformed;
static bool lockstep, up, eth_up;
enum { VIA_UART = 1u, VIA_ETH = 2u };
static uint32_t host_via = VIA_UART | VIA_ETH; /* where the node's frames go: the host's carrier, once heard */
/* one carrier's SLCAN input: the line so far */
typedef struct {
    uint32_t via;
    char line[32];
    uint32_t len;
} slcan_in_t;
static slcan_in_t uart_in = {VIA_UART, {0}, 0}, eth_in = {VIA_ETH, {0}, 0};
/* a locally administered address (the first byte's bit 1), the rest "TND" and 1 */
static const uint8_t own_mac[6] = {0x02, 0x54, 0x4E, 0x44, 0x00, 0x01};
/* the packet a frame goes out in: Ethernet's shortest, word aligned for the FIFO */
_Static_assert(SLCAN_LINE_MAX <= ETH_MIN_PAYLOAD, "a line fits in the shortest packet");
static union {
    uint32_t words[(ETH_HEADER + ETH_MIN_PAYLOAD) / 4u];
    uint8_t bytes[ETH_HEADER + ETH_MIN_PAYLOAD];
} eth_pkt;
static int32_t cost_fd = -1;
static uint32_t cost_buf[16], cost_n, cycle_counts;
static bool scaled;

/* SysTick counts down from its reload (main.c: one tick a period): the counts from a to b, within a tick */
static uint32_t counts(uint32_t a, uint32_t b) { return (a - b + SYST_RVR + 1u) % (SYST_RVR + 1u); }

/* a cycle ends at its SYNC: its counts are recorded (the first time, the clock's scale first) */
static void cycle_ends(void)
{
    if (!scaled) {
        /* the median of three: QEMU's icount moves its virtual clock on by the host's time where the core
         * idled (its warp), and the warp may land inside one loop, which then counts too many or none */
        scaled = true;
        const uint32_t loops = 100000u;
        uint32_t c[3];
        for (int k = 0; k < 3; ++k) {
            const uint32_t c0 = SYST_CVR;
            __asm volatile("1: subs %0, %0, #1\n\tbne 1b" : "+r"((uint32_t){loops}) : : "cc");
            c[k] = counts(c0, SYST_CVR);
        }
        const uint32_t lo = c[0] < c[1] ? c[0] : c[1], hi = c[0] < c[1] ? c[1] : c[0];
        const uint32_t scale[2] = {c[2] < lo ? lo : (c[2] > hi ? hi : c[2]), 2u * loops};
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

/* n characters of SLCAN out on the carriers in via: false when one of them dropped them */
static bool send_text(uint32_t via, const char *text, uint32_t n)
{
    bool ok = true;
    if (via & VIA_UART) {
        for (uint32_t k = 0; k < n && ok; ++k) {
            ok = put(text[k]);
        }
    }
    if ((via & VIA_ETH) && eth_up) {
        /* a line (at most SLCAN_LINE_MAX characters) after the header written once (board_init), its padding
         * the NULs after it: those the last, longer line left are cleared */
        static uint32_t last;
        uint8_t *payload = eth_pkt.bytes + ETH_HEADER;
        for (uint32_t k = 0; k < n; ++k) {
            payload[k] = (uint8_t)text[k];
        }
        for (uint32_t k = n; k < last; ++k) {
            payload[k] = 0u;
        }
        last = n;
        ok = lan9118_send(ETH0, eth_pkt.bytes, sizeof eth_pkt.bytes) && ok;
    }
    return ok;
}

static void reply(const slcan_in_t *in, const char *s)
{
    uint32_t n = 0;
    while (s[n]) {
        ++n;
    }
    (void)send_text(in->via, s, n);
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
    eth_up = lan9118_init(ETH0, own_mac);
    for (uint32_t k = 0; k < 6u; ++k) {
        eth_pkt.bytes[k] = 0xFFu; /* broadcast: a bus */
        eth_pkt.bytes[6u + k] = own_mac[k];
    }
    eth_pkt.bytes[12] = (uint8_t)(ETH_TYPE >> 8);
    eth_pkt.bytes[13] = (uint8_t)ETH_TYPE;
    up = true;
    if (irq) {
        NVIC_IPR_BYTE(UART0_RX_IRQN) = BOARD_NODE_PRIORITY;
        NVIC_IPR_BYTE(ETH0_IRQN) = BOARD_NODE_PRIORITY;
        NVIC_ICPR0 = 1u << ETH0_IRQN; /* pended while its line was active low, before lan9118_init */
        NVIC_ISER0 = (1u << UART0_RX_IRQN) | (eth_up ? 1u << ETH0_IRQN : 0u);
    }
}

uint32_t board_core_hz(void) { return 25000000u; }

bool board_tick_is_deadline(void) { return !lockstep; }

/* one SLCAN line: a frame for rx, a command answered, or a bell */
static void take_line(const slcan_in_t *in, void (*rx)(const hal_can_frame_t *f))
{
    const char *line = in->line;
    const uint32_t line_len = in->len;
    if (line_len == 0) {
        return;
    }
    hal_can_frame_t f;
    if (slcan_parse(line, line_len, &f)) {
        host_via = in->via;
        if (cost_fd >= 0 && f.id == TANDEM_PROTO_SYNC_FRAME_ID) {
            cycle_ends();
        }
        const uint32_t c0 = SYST_CVR;
        rx(&f);
        cycle_counts += counts(c0, SYST_CVR);
    } else if (line[0] == 't') {
        malformed++;
    } else if (line[0] == 'O' || line[0] == 'C' || line[0] == 'S') {
        reply(in, "\r");
    } else if (line[0] == 'V') {
        reply(in, "V1000\r");
    } else if (line[0] == 'N') {
        reply(in, "NA386\r");
    } else {
        reply(in, "\a");
    }
}

/* one character of a carrier's SLCAN */
static void take_char(slcan_in_t *in, char c, void (*rx)(const hal_can_frame_t *f))
{
    if (c == '\r') {
        take_line(in, rx);
        in->len = 0;
    } else if (c != '\n') {
        if (in->len < sizeof in->line) {
            in->line[in->len++] = c;
        } else {
            malformed++; /* too long for any frame: dropped up to its end */
        }
    }
}

void board_can_poll(void (*rx)(const hal_can_frame_t *f))
{
    /* each interrupt taken first: what comes meanwhile raises it again */
    UART_INT = 0x2u;
    while (UART_STATE & 2u) {
        take_char(&uart_in, (char)UART_DATA, rx);
    }
    if (!eth_up) {
        return;
    }
    lan9118_ack(ETH0);
    static uint8_t pkt[LAN9118_MTU];
    for (int32_t n; (n = lan9118_recv(ETH0, pkt, sizeof pkt)) != 0;) {
        if (n < 0 || (uint32_t)n < ETH_HEADER || pkt[12] != (uint8_t)(ETH_TYPE >> 8) || pkt[13] != (uint8_t)ETH_TYPE) {
            continue; /* not the CAN link's (an error, another protocol) */
        }
        for (int32_t k = ETH_HEADER; k < n && pkt[k] != 0; ++k) { /* up to the padding */
            take_char(&eth_in, (char)pkt[k], rx);
        }
        if (eth_in.len != 0) {
            malformed++; /* a line is whole in its packet: one cut off there is dropped */
            eth_in.len = 0;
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
    char out[SLCAN_LINE_MAX];
    const uint32_t n = slcan_format(f, out);
    if (!send_text(host_via, out, n)) {
        dropped++;
        return false;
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
        const int hi = slcan_hexval(text[2 * k]), lo = slcan_hexval(text[2 * k + 1]);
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
