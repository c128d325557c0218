"""The wall-clock event queue of a robot process.

It has EventQueue's interface (rmr/fleet/events.py: schedule, after,
cancel, next_time, step, pending, now), so the logical fleet's host code
and its reliable protocol run on it unchanged; only time is the wall
clock, in integer milliseconds since the fleet's epoch.

Invariant: `now` is the time of the event being run (frozen while it
runs), never earlier than its scheduled time; an event scheduled in the
past runs as soon as possible instead of raising. One thread at a time
touches the queue: the robot's loop or a Zenoh datagram callback, holding
the robot's lock (robot.py); other callbacks `post()` a call, which the
loop runs. The loop sleeps until the next event is due (prepare_wait,
sleep); scheduling an earlier event or posting wakes it, so a datagram
that schedules nothing sooner costs the loop no wake-up.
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
        self._until: int | None = None      # wall ms the loop sleeps until (None: running)

    def wall_ms(self) -> int:
        return int((time.time() - self.epoch) * 1000)

    # ---------------------------------------------------------------- EventQueue, on the wall clock

    def schedule(self, at: int, action: Callable[..., None], *args: Any,
                 keeps_alive: bool = True, phase: int = 0, lazy: bool = False) -> Event:
        """As EventQueue's, but a time already past runs as soon as possible.
        An event due before the sleeping loop's wake-up time wakes it, unless
        `lazy` (a retransmission timer: late by at most one loop wait)."""
        at = max(int(at), self.now)
        event = super().schedule(at, action, *args, keeps_alive=keeps_alive, phase=phase)
        if not lazy and self._until is not None and at < self._until:
            self._wake.set()
        return event

    def _time_of(self, event: Event) -> int:
        return max(event.time, self.wall_ms())

    # ---------------------------------------------------------------- other threads

    def post(self, action: Callable[..., None], *args: Any) -> None:
        """From any thread: run action(*args) on the robot's thread, now."""
        self._posted.append((action, args))
        self._wake.set()

    def prepare_wait(self, max_wait_s: float) -> float:
        """Holding the robot's lock: how long the loop may sleep (until the
        next event is due, at most max_wait_s); from now on an earlier event
        or a post wakes it."""
        self._wake.clear()
        if self._posted:
            return 0.0
        t = self.next_time()
        now = self.wall_ms()
        wait = max_wait_s if t is None else min(max_wait_s, max(0.0, (t - now) / 1000))
        self._until = now + int(wait * 1000)
        return wait

    def sleep(self, wait_s: float) -> None:
        """Without the lock: sleep what prepare_wait allowed, or until woken."""
        if wait_s > 0:
            self._wake.wait(wait_s)
        self._until = None

    def run_once(self) -> int:
        """Run posted calls and due events. Returns how many ran."""
        self._until = None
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
        return ran
