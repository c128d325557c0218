/* Native (desktop) port of the firmware host: the same image logic run as an
 * ordinary process, for tests and for comparing with the emulated MCUs. */
#include <stdio.h>
#include <stdlib.h>

#include "port.h"

void rmr_port_write(const char *s) { fputs(s, stdout); }

void rmr_port_exit(int status) {
    fflush(stdout);
    exit(status);
}

unsigned long rmr_port_stack_used(void) { return 0; }
