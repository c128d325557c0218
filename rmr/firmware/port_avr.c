/* ATmega328P port of the firmware host: USART0 console (simavr prints it),
 * exit by sleeping with interrupts off (simavr stops there). The exit status
 * is written first as a line "X <status>". */
#include <avr/interrupt.h>
#include <avr/io.h>
#include <avr/sleep.h>

#include "port.h"

static void put(char c) {
    while (!(UCSR0A & (1 << UDRE0))) {}
    UDR0 = (uint8_t)c;
}

void rmr_port_write(const char *s) {
    static uint8_t ready;
    if (!ready) {
        UBRR0 = 8;                               /* 115200 at 16 MHz (simavr ignores it) */
        UCSR0B = (uint8_t)(1 << TXEN0);
        ready = 1;
    }
    while (*s) put(*s++);
}

void rmr_port_exit(int status) {
    char line[8] = "X 0\n";
    if (status) line[2] = (char)('0' + (status % 10));
    rmr_port_write(line);
    while (!(UCSR0A & (1 << TXC0)) && !(UCSR0A & (1 << UDRE0))) {}
    cli();
    set_sleep_mode(SLEEP_MODE_PWR_DOWN);
    sleep_enable();
    sleep_cpu();
    for (;;) {}
}

/* Stack high-water mark: paint the free RAM before main (.init1), look at exit. */
extern uint8_t __bss_end;
#define PAINT 0xA5u

void rmr_port_paint(void) __attribute__((naked, used, section(".init1")));
void rmr_port_paint(void) {
    uint8_t *p = &__bss_end;
    while (p < (uint8_t *)RAMEND - 32) *p++ = PAINT;
}

unsigned long rmr_port_stack_used(void) {
    const uint8_t *p = &__bss_end;
    while (p <= (const uint8_t *)RAMEND && *p == PAINT) p++;
    return (unsigned long)((const uint8_t *)RAMEND + 1 - p);
}
