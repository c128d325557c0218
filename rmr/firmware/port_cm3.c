/* Cortex-M3 port of the firmware host: vector table, reset, semihosting
 * output and exit (QEMU: -semihosting). No libc beyond memcpy/memset. */
#include <stdint.h>

#include "port.h"

extern uint32_t _sidata, _sdata, _edata, _sbss, _ebss, _estack;
int main(void);
void rmr_reset(void);

static void fault_handler(void) { rmr_port_exit(3); }

__attribute__((section(".vectors"), used))
static void (*const vectors[16])(void) = {
    (void (*)(void))(&_estack), rmr_reset, fault_handler, fault_handler, fault_handler, fault_handler,
    fault_handler, 0, 0, 0, 0, fault_handler, fault_handler, 0, fault_handler, fault_handler};

static int semihost(int op, const void *arg) {
    register int r0 __asm__("r0") = op;
    register const void *r1 __asm__("r1") = arg;
    __asm__ volatile("bkpt 0xAB" : "+r"(r0) : "r"(r1) : "memory");
    return r0;
}

#define PAINT 0xA5A5A5A5u

void rmr_reset(void) {
    uint32_t *src = &_sidata, *dst, *sp;
    for (dst = &_sdata; dst < &_edata;) *dst++ = *src++;
    for (dst = &_sbss; dst < &_ebss;) *dst++ = 0;
    __asm__ volatile("mov %0, sp" : "=r"(sp));
    for (dst = &_ebss; dst < sp - 16;) *dst++ = PAINT;     /* stack high-water mark */
    rmr_port_exit(main());
}

unsigned long rmr_port_stack_used(void) {
    const uint32_t *p = &_ebss;
    while (p < &_estack && *p == PAINT) p++;
    return (unsigned long)((const uint8_t *)&_estack - (const uint8_t *)p);
}

void rmr_port_write(const char *s) { semihost(0x04, s); }      /* SYS_WRITE0 */

void rmr_port_exit(int status) {
    /* SYS_EXIT with ADP_Stopped_ApplicationExit; QEMU returns the status for 0 */
    static uint32_t block[2];
    block[0] = 0x20026u;
    block[1] = (uint32_t)status;
    semihost(0x18, status == 0 ? (const void *)0x20026u : (const void *)block);
    for (;;) {}
}
