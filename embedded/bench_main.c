/*
 * Measurement firmware, run under qemu-system-arm -icount shift=0: for every
 * entry of the call table (bench_calls_<precision>.c, from the meta files) it prints
 *     FUNC <name> <status> <stack bytes> <instructions per call x 100>
 *     ERRNO <name> <status> <errno after the call> (loop cannot close)
 * after one calibration line
 *     CAL <instructions> <SysTick ticks>
 * and returns 0, or 1 when a valid call does not return 0 or an unclosed
 * call does not return the "not assembled" status.
 *
 * Instructions: with -icount shift=0 QEMU advances its virtual clock by 1 ns
 * per guest instruction, and the SysTick counts the 25 MHz CPU clock of
 * mps2-an386, so a tick is a fixed number of instructions.  The calibration
 * loop of known length measures that number rather than assuming it.  Each
 * function runs in a batch of BATCH calls; an empty call through the same
 * loop is subtracted.
 *
 * Stack: the region below the current SP is painted, the call is made, and
 * the deepest word that changed gives the depth (callees in libgcc and
 * newlib included).  report.py subtracts the wrapper's own frame.
 */
#include "bench.h"
#include "example_io.h"

#include <errno.h>
#include <stdint.h>

#define SYST_CSR (*(volatile uint32_t *)0xE000E010u)
#define SYST_RVR (*(volatile uint32_t *)0xE000E014u)
#define SYST_CVR (*(volatile uint32_t *)0xE000E018u)
#define SYST_MASK 0x00FFFFFFu /* the counter is 24 bits wide */

#define BATCH 64
#define CAL_ITERATIONS 100000u /* x 2 instructions */
#define PAINT_WORDS 2048u      /* 8 KB probed below the SP */
#define PAINT 0xA5C3E1F7u

static void systick_start(void)
{
    SYST_RVR = SYST_MASK;
    SYST_CVR = 0u;
    SYST_CSR = 0x5u; /* enable, processor clock, no interrupt */
}

/* Down-counter: elapsed = start - now, modulo 2^24. */
static uint32_t ticks_since(uint32_t start)
{
    return (start - SYST_CVR) & SYST_MASK;
}

static int empty_call(void)
{
    return 0;
}

static uint32_t time_batch(bench_call fn)
{
    uint32_t t0;
    int i;
    t0 = SYST_CVR;
    for (i = 0; i < BATCH; ++i) (void)fn();
    return ticks_since(t0);
}

/* Exactly 2 * n instructions (subs + bne per iteration), plus the set-up. */
static uint32_t time_known_loop(uint32_t n)
{
    uint32_t t0 = SYST_CVR;
    __asm__ volatile("1: subs %0, %0, #1\n\tbne 1b" : "+r"(n) : : "cc");
    return ticks_since(t0);
}

static __attribute__((noinline)) uint32_t stack_depth(bench_call fn)
{
    uint32_t *sp, *lo, *w;
    __asm__ volatile("mov %0, sp" : "=r"(sp));
    lo = sp - PAINT_WORDS;
    for (w = lo; w < sp; ++w) *(volatile uint32_t *)w = PAINT;
    (void)fn();
    for (w = lo; w < sp && *(volatile uint32_t *)w == PAINT; ++w) {
    }
    return (uint32_t)((uintptr_t)sp - (uintptr_t)w);
}

int main(void)
{
    char line[128], *e;
    uint32_t cal_ticks, empty_ticks;
    int i, failed = 0;

    if (bench_setup() != 0) {
        example_write_line("SETUP failed");
        return 1;
    }
    systick_start();
    cal_ticks = time_known_loop(CAL_ITERATIONS);
    e = example_put_str(line, "CAL ");
    e = example_put_u32(e, 2u * CAL_ITERATIONS);
    e = example_put_str(e, " ");
    example_put_u32(e, cal_ticks);
    example_write_line(line);
    empty_ticks = time_batch(empty_call);

    for (i = 0; i < bench_count; ++i) {
        const bench_entry *b = &bench_entries[i];
        int st = b->valid();
        uint32_t depth = stack_depth(b->valid);
        uint32_t ticks = time_batch(b->valid);
        /* instructions x 100 per call, from ticks and the calibration */
        uint64_t net = ticks > empty_ticks ? ticks - empty_ticks : 0u;
        uint64_t insn100 = (net * 2u * CAL_ITERATIONS * 100u + (uint64_t)cal_ticks * BATCH / 2u) /
                           ((uint64_t)cal_ticks * BATCH);
        if (st != 0) failed = 1;
        e = example_put_str(line, "FUNC ");
        e = example_put_str(e, b->name);
        e = example_put_str(e, " ");
        e = example_put_i32(e, st);
        e = example_put_str(e, " ");
        e = example_put_u32(e, depth);
        e = example_put_str(e, " ");
        example_put_u32(e, (uint32_t)insn100);
        example_write_line(line);
    }
    for (i = 0; i < bench_count; ++i) {
        const bench_entry *b = &bench_entries[i];
        int st, err;
        if (b->unclosed == 0) continue;
        errno = 0;
        st = b->unclosed();
        err = errno;
        if (st != bench_not_assembled) failed = 1;
        e = example_put_str(line, "ERRNO ");
        e = example_put_str(e, b->name);
        e = example_put_str(e, " ");
        e = example_put_i32(e, st);
        e = example_put_str(e, " ");
        example_put_i32(e, err);
        example_write_line(line);
    }
    return failed;
}
