/*
 * Semihosting calls (ARM "Semihosting for AArch32 and AArch64", v2):
 * operation number in r0, argument in r1, trap with BKPT 0xAB on M-profile.
 * Also the example's line output (example_io.h) for the target.
 */
#include "semihost.h"
#include "example_io.h"

#include <stdint.h>

#define SYS_WRITE0 0x04
#define SYS_EXIT_EXTENDED 0x20
#define ADP_STOPPED_APPLICATION_EXIT 0x20026u

static uintptr_t semihost_call(uintptr_t op, uintptr_t arg)
{
    register uintptr_t r0 __asm__("r0") = op;
    register uintptr_t r1 __asm__("r1") = arg;
    __asm__ volatile("bkpt 0xab" : "+r"(r0) : "r"(r1) : "memory");
    return r0;
}

void semihost_write0(const char *s)
{
    semihost_call(SYS_WRITE0, (uintptr_t)s);
}

void semihost_exit(int status)
{
    /* SYS_EXIT_EXTENDED carries the status; plain SYS_EXIT on AArch32 only
     * says "stopped" and loses it. */
    static volatile uint32_t block[2];
    block[0] = ADP_STOPPED_APPLICATION_EXIT;
    block[1] = (uint32_t)status;
    semihost_call(SYS_EXIT_EXTENDED, (uintptr_t)block);
    for (;;) {
    }
}

void example_write_line(const char *line)
{
    semihost_write0(line);
    semihost_write0("\n");
}

void example_write_warning(const char *line)
{
    semihost_write0("warning: ");
    example_write_line(line);
}
