"""The wall-clock event queue of a robot process.

It has EventQueue's interface (rmr/fleet/events.py: schedule, after,
cancel, next_time, step, pending, now), so the logical fleet's host code
and its reliable protocol run on it unchanged; only time is the wall
clock, in integer milliseconds since the fleet's epoch.

Invariant: `now` is the time of the event being run (frozen while it
runs), never earlier than its scheduled time; an event scheduled in the
past runs as soon as possible instead of raising. Other threads (Zenoh
callbacks) never touch the VM: they `post()` a call, which the robot's one
thread runs as an event.
"""

from __future__ import annotations

import collections
import threading
import time
from typing import Any, Callable

from rmr.fleet.events import Event, EventQueue


class WallClock(EventQueue):
    def __init__(self, epoch: float | None = None) -> None:
        super().__init__()
        self.epoch = time.time() if epoch is None else epoch
        self.now = self.wall_ms()
        self._posted: collections.deque = collections.deque()
        self._wake = threading.Event()

    def wall_ms(self) -> int:
        return int((time.time() - self.epoch) * 1000)

    # ---------------------------------------------------------------- EventQueue, on the wall clock

    def schedule(self, at: int, action: Callable[..., None], *args: Any,
                 keeps_alive: bool = True, phase: int = 0) -> Event:
        """As EventQueue's, but a time already past runs as soon as possible."""
        return super().schedule(max(int(at), self.now), action, *args,
                                keeps_alive=keeps_alive, phase=phase)

    def _time_of(self, event: Event) -> int:
        return max(event.time, self.wall_ms())

    # ---------------------------------------------------------------- other threads

    def post(self, action: Callable[..., None], *args: Any) -> None:
        """From any thread: run action(*args) on the robot's thread, now."""
        self._posted.append((action, args))
        self._wake.set()

    def wait(self, max_wait_s: float) -> None:
        """Sleep until the next event is due, something is posted, or max_wait_s."""
        if self._posted:
            return
        t = self.next_time()
        wait = max_wait_s if t is None else min(max_wait_s, max(0.0, (t - self.wall_ms()) / 1000))
        if wait > 0:
            self._wake.wait(wait)
        self._wake.clear()

    def run_once(self, max_wait_s: float = 0.05) -> int:
        """Run posted calls and due events; wait at most max_wait_s for more.
        Returns how many ran."""
        ran = 0
        while self._posted:
            action, args = self._posted.popleft()
            self.now = max(self.now, self.wall_ms())
            action(*args)
            ran += 1
        while (t := self.next_time()) is not None and t <= self.wall_ms():
            self.step()
            ran += 1
            if self._posted:
                return ran
        if not ran and max_wait_s > 0:
            self.wait(max_wait_s)
        return ran
