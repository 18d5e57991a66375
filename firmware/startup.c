/* Minimal Cortex-M4F startup for the self-test image on QEMU's mps2-an386: vector table,
 * .data copy, .bss clear, FPU enable, main(), and the exit status through semihosting. */
#include <stdint.h>

#include "semihost.h"

extern uint32_t _sidata, _sdata, _edata, _sbss, _ebss, _estack;
int main(void);
void Reset_Handler(void) __attribute__((noreturn));
void Fault_Handler(void) __attribute__((noreturn));

#define SYS_WRITE0 0x04
#define SYS_EXIT 0x18
#define SYS_EXIT_EXTENDED 0x20
#define ADP_Stopped_ApplicationExit 0x20026

static uint32_t semihost_call(uint32_t op, const void *arg)
{
    register uint32_t r0 __asm__("r0") = op;
    register const void *r1 __asm__("r1") = arg;
    __asm__ volatile("bkpt 0xAB" : "+r"(r0) : "r"(r1) : "memory");
    return r0;
}

void semihost_write(const char *text)
{
    (void)semihost_call(SYS_WRITE0, text);
}

void semihost_write_int(long value)
{
    char buf[24];
    char *p = buf + sizeof buf - 1;
    unsigned long v = value < 0 ? 0UL - (unsigned long)value : (unsigned long)value;
    *p = '\0';
    do {
        *--p = (char)('0' + (int)(v % 10UL));
        v /= 10UL;
    } while (v != 0UL);
    if (value < 0) {
        *--p = '-';
    }
    semihost_write(p);
}

void semihost_exit(int status)
{
    /* SYS_EXIT_EXTENDED passes the status itself; QEMU exits with it. */
    const uint32_t block[2] = { ADP_Stopped_ApplicationExit, (uint32_t)status };
    (void)semihost_call(SYS_EXIT_EXTENDED, block);
    for (;;) {
    }
}

void Reset_Handler(void)
{
    uint32_t *src = &_sidata, *dst = &_sdata;
    volatile uint32_t *const cpacr = (volatile uint32_t *)0xE000ED88u;
    while (dst < &_edata) {
        *dst++ = *src++;
    }
    for (dst = &_sbss; dst < &_ebss; ++dst) {
        *dst = 0u;
    }
    *cpacr |= 0xFu << 20;          /* CP10, CP11: full access to the FPU */
    __asm__ volatile("dsb\n\tisb" ::: "memory");
    semihost_exit(main());
}

void Fault_Handler(void)
{
    semihost_write("FAULT: the CPU took a fault exception (hard, memory, bus or usage fault)\n");
    semihost_exit(3);
}

typedef void (*handler_fn)(void);
struct vector_table {
    uint32_t *initial_sp;
    handler_fn handlers[15];
};

__attribute__((section(".vectors"), used))
static const struct vector_table vectors = {
    &_estack,
    {
        Reset_Handler,          /* reset */
        Fault_Handler,          /* NMI */
        Fault_Handler,          /* hard fault */
        Fault_Handler,          /* memory management fault */
        Fault_Handler,          /* bus fault */
        Fault_Handler,          /* usage fault */
        0, 0, 0, 0,             /* reserved */
        Fault_Handler,          /* SVCall */
        Fault_Handler,          /* debug monitor */
        0,                      /* reserved */
        Fault_Handler,          /* PendSV */
        Fault_Handler,          /* SysTick */
    },
};
