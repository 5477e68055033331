"""The server on SimPy's real-time clock, taking calls from other threads between its events.

:class:`LiveEnvironment` is ``simpy.rt.RealtimeEnvironment`` on the runs' integer-microsecond
clock: at ``speed`` 1 a virtual second takes a wall second, so the cost model paces the server
as it paced the simulated one; at ``speed`` 10 ten virtual seconds take one.

Another thread (the web server) hands work to the run with :meth:`LiveEnvironment.submit`. Each
call runs in the run's thread as the callback of an event of its own, at a virtual instant
where nothing else happens: strictly after the last event processed and the last call placed,
strictly before the next event due, as near the wall clock's virtual time as that allows. A
call waits for a step whose gap has room. Since no
other event shares its instant, a replay that makes the same thing happen at the same virtual
time, in an ordinary ``simpy.Environment``, sees the same order of events.

:meth:`LiveEnvironment.hold` stands the clock still until the next call comes: events of the
current instant still run, later ones wait. When the call comes it is placed at the first free
instant after the held one (not where the wall clock says: at a high speed a microsecond of
the wall is seconds of the run), and the clock goes on from there. The wall time held is no
virtual time, so a replay is unchanged by it.
"""

from __future__ import annotations

import math
import queue
from collections import deque
from collections.abc import Callable
from time import monotonic

import simpy
import simpy.rt

from repro.events.costs import US_PER_S


class Stopped(Exception):
    """The run was stopped from outside (:meth:`LiveEnvironment.stop`) before its end.

    Control flow, so not a :class:`~repro.errors.ReproException`: nothing was wrong.
    """


_STOP = object()  # the call that stops the run


class LiveEnvironment(simpy.rt.RealtimeEnvironment):
    """A real-time environment that other threads can call into, between its events.

    Args:
        speed: virtual seconds per wall second (1: real time). Never strict: when the work
            takes longer than its virtual cost the clock falls behind the wall clock, and
            catches up as soon as it can (``lag_s`` tells by how much it was behind, at most).
    """

    def __init__(self, *, speed: float) -> None:
        if not (math.isfinite(speed) and speed > 0):
            raise ValueError(f"speed must be a finite number > 0, got {speed!r}")
        super().__init__(factor=1.0 / (US_PER_S * speed), strict=False)
        self.lag_s = 0.0
        self._calls: queue.SimpleQueue = queue.SimpleQueue()
        self._waiting: deque[Callable[[], None]] = deque()
        self._last_placed = -1
        self._held = False

    def submit(self, call: Callable[[], None]) -> None:
        """Have ``call()`` run in the run's thread at a virtual instant of its own (thread-safe)."""
        self._calls.put(call)

    def stop(self) -> None:
        """Make the run raise :class:`Stopped` at its next step (thread-safe)."""
        self._calls.put(_STOP)

    def hold(self) -> None:
        """Stand the clock still at the current instant until the next call comes (run's thread)."""
        self._held = True

    def step(self) -> None:
        """Wait until the next event is due, placing submitted calls meanwhile; process it."""
        while True:
            self._take_calls()
            if self._held and self._waiting:  # the call came: placed first, the clock goes on
                self._held = False
                self._place(at_once=True)
                self.env_start, self.real_start = self.now, monotonic()
            self._place()
            due = self.peek()
            if self._held:
                wait = 0.0 if due <= self.now else math.inf
            else:
                wait = (self.real_start + (due - self.env_start) * self.factor - monotonic()
                        if due != simpy.core.Infinity else 0.0)
            if wait <= 0:
                break
            try:
                self._take(self._calls.get(timeout=None if wait == math.inf else wait))
            except queue.Empty:
                break
        self.lag_s = max(self.lag_s, -wait)
        simpy.Environment.step(self)

    def _take_calls(self) -> None:
        while True:
            try:
                self._take(self._calls.get_nowait())
            except queue.Empty:
                return

    def _take(self, call: object) -> None:
        if call is _STOP:
            raise Stopped
        self._waiting.append(call)

    def _place(self, *, at_once: bool = False) -> None:
        """Schedule the first waiting call alone in the gap before the next event, if any.

        At the wall clock's virtual time if the gap allows; at the gap's first instant if
        ``at_once`` or the wall clock is behind.
        """
        if not self._waiting:
            return
        first = max(self.now, self._last_placed) + 1
        last = self.peek() - 1
        if first > last:
            return
        at = first if at_once else min(max(first, self._wall_now_us()), last)
        call = self._waiting.popleft()
        self._last_placed = int(at)
        self.timeout(int(at) - self.now).callbacks.append(lambda _event: call())

    def _wall_now_us(self) -> int:
        """The virtual time the wall clock says it is now."""
        return math.floor(self.env_start + (monotonic() - self.real_start) / self.factor)
