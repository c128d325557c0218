"""The loop that steps a world and a navigator together (the reference
models and the motion tests): physics at the world's rate (60 Hz), sensing
and control at the profile's control rate. The physical host
(rmr/sim/host.py) has its own loop, driven by the fleet's event queue."""

from __future__ import annotations

from rmr.sim.motion import Navigator
from rmr.sim.sensing import SensorReadings
from rmr.sim.world import World


class Simulation:
    """Physics at the world's rate; sensing and control at the control rate."""

    def __init__(self, world: World, navigator: Navigator, recorder=None):
        self.world = world
        self.navigator = navigator
        self.recorder = recorder
        self.control_period = 1.0 / world.scenario.body.control_rate
        self._next_control = 0.0
        self.readings: SensorReadings | None = None
        self.after_control = None       # (sim, v, w) -> (v, w): a host's own commands

    def step(self) -> None:
        w = self.world
        if w.time + 1e-9 >= self._next_control:
            self.readings = w.sense()
            v, om = self.navigator.control(self.readings, self.control_period)
            if self.after_control is not None:
                v, om = self.after_control(self, v, om)
            w.command(v, om)
            self._next_control += self.control_period
        w.step()
        if self.recorder is not None:
            self.recorder.frame(self)

    def run(self, until: float, stop_when=None) -> None:
        while self.world.time < until - 1e-9:
            self.step()
            if stop_when is not None and stop_when(self):
                break
