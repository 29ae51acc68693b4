/*
 * Memory of an STM32F407-class Cortex-M4F (1 MB flash, 128 KB SRAM) placed
 * where QEMU's mps2-an386 has memory (SSRAM1 at 0, SSRAM2/3 at 0x20000000),
 * so a build that links here also fits a typical 168 MHz part.
 */
ENTRY(Reset_Handler)

MEMORY
{
    FLASH (rx)  : ORIGIN = 0x00000000, LENGTH = 1024K
    RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 128K
}

/* The stack sits at the top of RAM and grows down towards .bss. */
_estack = ORIGIN(RAM) + LENGTH(RAM);
_stack_size = 16K;

SECTIONS
{
    .vectors : { KEEP(*(.vectors)) } > FLASH

    .text :
    {
        *(.text .text.*)
        *(.rodata .rodata.*)
        . = ALIGN(4);
    } > FLASH

    /* libgcc's unwinder tables, kept only if something refers to them. */
    .ARM.exidx : { *(.ARM.exidx* .gnu.linkonce.armexidx.*) } > FLASH

    _sidata = LOADADDR(.data);
    .data :
    {
        _sdata = .;
        *(.data .data.*)
        . = ALIGN(4);
        _edata = .;
    } > RAM AT > FLASH

    .bss (NOLOAD) :
    {
        _sbss = .;
        *(.bss .bss.* COMMON)
        . = ALIGN(4);
        _ebss = .;
        end = .;  /* newlib's sbrk would start here; nothing here allocates */
    } > RAM

    /* Fail the link, not the run, when the stack does not fit. */
    ASSERT(_ebss + _stack_size <= _estack, "RAM overflow: .data + .bss + stack exceed RAM")
}
