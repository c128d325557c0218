"""The discrete-event queue of a logical fleet run.

Virtual time is an integer number of milliseconds (the bytecode's unit), so
that no float rounding can make two runs of the same seed diverge.

Invariant: events leave the queue in (time, phase, insertion order) order;
two events of the same phase at the same millisecond run in the order they
were scheduled. Timers (phase 1) run after everything else of their
millisecond, so a fact arriving exactly at a deadline still meets it
(the thesis' t' - t <= d). That is the whole tie-breaking rule.
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass, field
from typing import Any, Callable


@dataclass(order=True, slots=True)
class Event:
    time: int
    phase: int
    seq: int
    action: Callable[..., None] = field(compare=False)
    args: tuple[Any, ...] = field(compare=False, default=())
    cancelled: bool = field(compare=False, default=False)
    # Background events (retransmission timers whose message is already
    # acknowledged are cancelled instead) do not keep a run alive.
    keeps_alive: bool = field(compare=False, default=True)


class EventQueue:
    def __init__(self) -> None:
        self._heap: list[Event] = []
        self._seq = 0
        self._live = 0
        self.now = 0

    def schedule(self, at: int, action: Callable[..., None], *args: Any,
                 keeps_alive: bool = True, phase: int = 0) -> Event:
        if at < self.now:
            raise ValueError(f"event scheduled in the past ({at} < {self.now})")
        event = Event(int(at), phase, self._seq, action, args, keeps_alive=keeps_alive)
        self._seq += 1
        if keeps_alive:
            self._live += 1
        heapq.heappush(self._heap, event)
        return event

    def after(self, delay: int, action: Callable[..., None], *args: Any) -> Event:
        return self.schedule(self.now + max(0, int(delay)), action, *args)

    def cancel(self, event: Event) -> None:
        if not event.cancelled:
            event.cancelled = True
            if event.keeps_alive:
                self._live -= 1

    def pending(self) -> int:
        """Number of live (not cancelled) events still to run."""
        return self._live

    def next_time(self) -> int | None:
        self._drop_cancelled()
        return self._heap[0].time if self._heap else None

    def step(self) -> Event | None:
        """Run the next live event; None when the queue is empty."""
        self._drop_cancelled()
        if not self._heap:
            return None
        event = heapq.heappop(self._heap)
        if event.keeps_alive:
            self._live -= 1
        event.cancelled = True
        self.now = self._time_of(event)
        event.action(*event.args)
        return event

    def _time_of(self, event: Event) -> int:
        """The clock while `event` runs: its own time (virtual time; the
        wall-clock queue of rmr/net overrides it)."""
        return event.time

    def run(self, until: int | None = None) -> None:
        while True:
            t = self.next_time()
            if t is None or (until is not None and t > until):
                break
            self.step()
        if until is not None and self.now < until and self._live:
            self.now = until

    def _drop_cancelled(self) -> None:
        while self._heap and self._heap[0].cancelled:
            heapq.heappop(self._heap)
