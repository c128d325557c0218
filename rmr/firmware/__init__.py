"""Robot firmware: the C VM core cross-built for microcontrollers, with a
small scripted host, run under an emulator (QEMU for Cortex-M3, simavr for
the ATmega328P). See docs/firmware.md.

    build.py   toolchains, flags, the per-program image, sizes
    run.py     the emulator run and its console read back as a fleet result
    host.c     the firmware's host: event queue, action drivers, the console
    port_*.c   per-MCU startup, console and exit
"""
