/* Memory map of Arm MPS2 + AN386 (Cortex-M4 with FPU) as QEMU models it (machine mps2-an386):
 * ZBT SSRAM1 at 0x00000000 (4 MiB, code; the vector table sits at its start) and
 * ZBT SSRAM2/3 at 0x20000000 (4 MiB, data and stack). Used only by the self-test image. */
ENTRY(Reset_Handler)

MEMORY
{
    CODE (rx)  : ORIGIN = 0x00000000, LENGTH = 4M
    RAM  (rwx) : ORIGIN = 0x20000000, LENGTH = 4M
}

STACK_SIZE = 0x10000;   /* 64 KiB: far above what the generated code needs; measured at run time */

SECTIONS
{
    .text :
    {
        KEEP(*(.vectors))
        *(.text .text.*)
        *(.rodata .rodata.*)
        . = ALIGN(4);
    } > CODE

    .ARM.exidx :
    {
        *(.ARM.exidx* .gnu.linkonce.armexidx.*)
    } > CODE

    _sidata = LOADADDR(.data);
    .data : ALIGN(4)
    {
        _sdata = .;
        *(.data .data.*)
        . = ALIGN(4);
        _edata = .;
    } > RAM AT > CODE

    .bss (NOLOAD) : ALIGN(4)
    {
        _sbss = .;
        *(.bss .bss.* COMMON)
        . = ALIGN(4);
        _ebss = .;
    } > RAM

    .stack (NOLOAD) : ALIGN(8)
    {
        _sstack = .;
        . = . + STACK_SIZE;
        _estack = .;
    } > RAM

    /* newlib's sbrk (used by nothing here, but referenced by libc objects) */
    end = _ebss;
    _end = _ebss;
}
