/* port.h: what the firmware host needs from its MCU: text out and exit. */
#ifndef RMR_PORT_H
#define RMR_PORT_H

void rmr_port_write(const char *s);          /* NUL-terminated text to the console */
void rmr_port_exit(int status);              /* stop the MCU (emulator exit status) */
unsigned long rmr_port_stack_used(void);     /* bytes of stack touched so far (0: unknown) */

#endif
