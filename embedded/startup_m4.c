/*
 * Minimal Cortex-M4F start-up for a bare-metal run under QEMU: vector table,
 * .data copy, .bss clear, FPU enable, main(), and the exit status back to
 * the host by semihosting.  A fault ends the run with status 3, so a crash is
 * a failure and not a hang.
 */
#include "semihost.h"

#include <stdint.h>

extern uint32_t _sidata[], _sdata[], _edata[], _sbss[], _ebss[], _estack[];
int main(void);

#define SCB_CPACR (*(volatile uint32_t *)0xE000ED88u)

void Reset_Handler(void) __attribute__((noreturn));
void Fault_Handler(void) __attribute__((noreturn));

void Reset_Handler(void)
{
    uint32_t *src = _sidata, *dst;
    for (dst = _sdata; dst < _edata;) *dst++ = *src++;
    for (dst = _sbss; dst < _ebss;) *dst++ = 0u;
    /* Full access to CP10/CP11 (the FPU) before any floating-point
     * instruction runs; the barriers make it take effect at once. */
    SCB_CPACR |= 0xFu << 20;
    __asm__ volatile("dsb\n\tisb" ::: "memory");
    semihost_exit(main());
}

void Fault_Handler(void)
{
    semihost_write0("FAULT: the target took an exception\n");
    semihost_exit(3);
}

/* The initial SP, then reset and the 14 system exceptions (NMI .. SysTick).
 * A struct, because ISO C has no conversion from the stack's address (an
 * object pointer) to the function-pointer type of the other entries. */
typedef struct {
    uint32_t *initial_sp;
    void (*handler[15])(void);
} vector_table;

__attribute__((section(".vectors"), used)) static const vector_table vectors = {
    _estack,
    {Reset_Handler, Fault_Handler, Fault_Handler, Fault_Handler, Fault_Handler, Fault_Handler, 0, 0, 0, 0,
     Fault_Handler, Fault_Handler, 0, Fault_Handler, Fault_Handler},
};
