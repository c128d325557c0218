"""Native formation actions for the physical host (see rmr/sim/natives.py):
form_line, form_shape, form_circle. Registered with `@native(name)`."""

from __future__ import annotations

from rmr.sim.natives import native  # noqa: F401
