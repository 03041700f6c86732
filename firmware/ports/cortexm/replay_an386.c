/* replay_an386.c - the target replay on QEMU's mps2-an386 (Cortex-M4F): the
 * node (fw_replay.h) on a recorded input stream, read and written through
 * ARM semihosting (the debugger's file calls, here QEMU's):
 *   replay.in       the stream (tandem_hil replay LOG --export)
 *   replay.frames   the frames the node sent, per cycle
 *   replay.cost     first the clock's scale, measured: u32 counts over a loop
 *                   of u32 instructions; then per cycle, SysTick counts over
 *                   the input frames and over the host requests. With
 *                   `-icount shift=0` QEMU runs one instruction per virtual
 *                   nanosecond and SysTick counts the 25 MHz system clock:
 *                   one count should be 40 instructions, and the loop says.
 * in the directory QEMU was started from. It leaves QEMU with status 0 when
 * the whole stream was replayed, 1 otherwise (a message on QEMU's stderr). */
#include <stdint.h>

#include "fw_replay.h"
#include "port.h" /* the contract this port honours */
#include "semihost.h"

#define SYST_CSR (*(volatile uint32_t *)0xE000E010u)
#define SYST_RVR (*(volatile uint32_t *)0xE000E014u)
#define SYST_CVR (*(volatile uint32_t *)0xE000E018u)

typedef struct {
    int32_t in, out[2];
    uint32_t last, count;
} io_t;

static int rd(void *ctx, void *buf, uint32_t n) { return sh_read(((io_t *)ctx)->in, buf, n); }

static int wr(void *ctx, int which, const void *buf, uint32_t n) { return sh_write(((io_t *)ctx)->out[which], buf, n); }

/* SysTick counts down over 24 bits: the elapsed counts, as a rising number */
static uint32_t clock_counts(void *ctx)
{
    io_t *io = ctx;
    const uint32_t now = SYST_CVR;
    io->count += (io->last - now) & 0xFFFFFFu;
    io->last = now;
    return io->count;
}

static void stop(const char *why)
{
    if (why) {
        semihost(SYS_WRITE0, "replay_an386: ");
        semihost(SYS_WRITE0, why);
        semihost(SYS_WRITE0, "\n");
    }
    semihost(SYS_EXIT, (const void *)(uintptr_t)(why ? EXIT_ERROR : EXIT_OK));
}

/* the tick: the replay steps on its recorded inputs, not on a timer */
void SysTick_Handler(void) {}

int main(void)
{
    static fw_app_t app;
    io_t io = {sh_open("replay.in", MODE_RB), {sh_open("replay.frames", MODE_WB), sh_open("replay.cost", MODE_WB)}, 0, 0};
    if (io.in < 0 || io.out[0] < 0 || io.out[1] < 0) {
        stop("cannot open replay.in, replay.frames or replay.cost");
    }
    SYST_RVR = 0xFFFFFFu;
    SYST_CVR = 0;
    SYST_CSR = 5u; /* processor clock, no interrupt, enable */
    io.last = SYST_CVR;
    /* the scale: a loop of two instructions (subs, bne) a known number of times */
    const uint32_t loops = 200000u;
    const uint32_t c0 = clock_counts(&io);
    __asm volatile("1: subs %0, %0, #1\n\tbne 1b" : "+r"((uint32_t){loops}) : : "cc");
    const uint32_t scale[2] = {clock_counts(&io) - c0, 2u * loops};
    if (wr(&io, FW_REPLAY_COST, scale, sizeof scale) != 0) {
        stop("cannot write replay.cost");
    }
    const fw_replay_io_t rio = {rd, wr, clock_counts, &io};
    uint32_t cycles = 0;
    const fw_replay_status_t s = fw_replay_run(&app, &rio, &cycles);
    for (int k = 0; k < 3; ++k) {
        sh_close(k == 0 ? io.in : io.out[k - 1]);
    }
    stop(s == FW_REPLAY_OK ? 0 : fw_replay_status_text(s));
    return 0;
}
