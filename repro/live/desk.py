"""Where the run and the pages meet: each person's current pair, her answers, the run's end.

The run's thread puts a pair on a user's seat (:meth:`Desk.show`); the web server's thread reads
what her page shows (:meth:`Desk.view`) and hands in her choice (:meth:`Desk.answer`), which is
checked here: only the pair on her seat, once, while the run goes on. A refused answer raises
:class:`Stale` or :class:`Malformed` and changes nothing. An accepted one counts once the run
says it entered the server's queue; one the run's end overtakes is refused then, as stale.
Every change is announced to the watchers (:meth:`Desk.watch`), from whichever thread made it.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import Future
from dataclasses import dataclass, field

from repro.errors import ReproException

Deliver = Callable[[int, bool, int, Callable[[], None]], None]
"""Passes an accepted choice on to the run: (pair number, whether the new controller won, wall
clock time in microseconds since the epoch, what to call once it entered the server's queue)."""


class Refused(ReproException):
    """An answer the desk will not take; the message says why, in a sentence for the page.

    Not a :class:`~repro.errors.ReproError`: the page is told, the command goes on.
    """


class Stale(Refused):
    """An answer to a pair that is not asked (any more), or a second answer to it."""


class Malformed(Refused):
    """An answer that does not say which robot of which pair won."""


@dataclass
class _Seat:
    """One person's place: the pair she is shown, whether she answered it, how often she did."""

    pair: dict | None = None
    number: int = 0
    deliver: Deliver | None = None
    answered: bool = False
    count: int = 0
    version: int = 0
    sent: list[Future[int]] = field(default_factory=list)  # accepted, not yet in the queue


class Desk:
    """The people's seats of one live run (thread-safe).

    Args:
        users: the users answered by people.
        about: what every view also says (the condition, the arena), JSON-ready.
    """

    def __init__(self, users: Sequence[int], *, about: Mapping[str, object]) -> None:
        self.about = dict(about)
        self._seats = {user: _Seat() for user in users}
        self._lock = threading.Lock()
        self._watchers: list[Callable[[], None]] = []
        self._ended: str | None = None

    @property
    def users(self) -> list[int]:
        """The users answered by people."""
        return list(self._seats)

    def watch(self, watcher: Callable[[], None]) -> None:
        """Have ``watcher()`` called after every change (in the changing thread)."""
        self._watchers.append(watcher)

    def show(self, user: int, *, robots: Sequence[tuple[int, list]], deliver: Deliver) -> None:
        """Put the next pair on ``user``'s seat (numbered 1, 2, ... per person).

        Args:
            user: the person.
            robots: (controller id, path as a list of [x, y]) of the new one, then the other.
            deliver: what passes her accepted choice on to the run.
        """
        with self._lock:
            seat = self._seats[user]
            seat.number += 1
            seat.pair = {"number": seat.number,
                         "robots": [{"id": cid, "xy": xy} for cid, xy in robots]}
            seat.deliver, seat.answered = deliver, False
            seat.version += 1
        self._announce()

    def answer(self, user: int, *, pair: object, winner: object) -> Future[int]:
        """Take ``user``'s choice of ``winner`` in pair number ``pair``.

        Returns:
            A future of her answer count, once the answer entered the server's queue; it
            fails with :class:`Stale` if the run ends first.

        Raises:
            Malformed: ``pair`` or ``winner`` is not a whole number, or ``winner`` is not one
                of the robots of the pair on her seat.
            Stale: the run has ended, ``pair`` is not the pair on her seat, or she has
                answered it already.
        """
        if not (_whole(pair) and _whole(winner)):
            raise Malformed("an answer is {\"pair\": <pair number>, \"winner\": <robot id>}, "
                            "both whole numbers")
        with self._lock:
            seat = self._seats[user]
            if self._ended is not None:
                raise Stale("the run has ended; no more answers are taken")
            if seat.pair is None or pair != seat.number:
                raise Stale(f"pair {pair} is not asked: "
                            + (f"pair {seat.number} is" if seat.pair else "no pair is"))
            if seat.answered:
                raise Stale(f"pair {pair} is answered already")
            ids = [robot["id"] for robot in seat.pair["robots"]]
            if winner not in ids:
                raise Malformed(f"robot {winner} is not in pair {pair} ({ids[0]} or {ids[1]})")
            seat.answered = True
            seat.version += 1
            counted: Future[int] = Future()
            seat.sent.append(counted)
            seat.deliver(seat.number, winner == ids[0], time.time_ns() // 1000,
                         lambda: self._entered(user, counted))
        self._announce()
        return counted

    def _entered(self, user: int, counted: Future[int]) -> None:
        """Count an answer of ``user``'s: it entered the server's queue (the run's thread)."""
        with self._lock:
            seat = self._seats[user]
            seat.sent.remove(counted)
            seat.count += 1
            seat.version += 1
            counted.set_result(seat.count)
        self._announce()

    def end(self, note: str) -> None:
        """Close the desk: the run is over; every later answer is stale.

        ``note`` says how, as the end of "The run has ended: ...". Call it from the run's
        thread once the run is over: answers accepted but not yet in the server's queue are
        refused then.
        """
        with self._lock:
            self._ended = note
            for seat in self._seats.values():
                seat.version += 1
                for counted in seat.sent:
                    counted.set_exception(Stale("the run ended before this answer reached "
                                                "the server; it was not used"))
                seat.sent.clear()
        self._announce()

    def view(self, user: int) -> dict:
        """What ``user``'s page shows now, JSON-ready; ``version`` grows with every change.

        ``status`` is ``choose`` (a pair waits for her answer), ``wait`` (no pair yet, or her
        answer is in and the next pair is not) or ``ended`` (with ``note``).
        """
        with self._lock:
            seat = self._seats[user]
            status = ("ended" if self._ended is not None else
                      "choose" if seat.pair is not None and not seat.answered else "wait")
            return {**self.about, "user": user, "version": seat.version, "status": status,
                    "answers": seat.count, "pair": seat.pair if status == "choose" else None,
                    "note": self._ended}

    def _announce(self) -> None:
        for watcher in self._watchers:
            watcher()


def _whole(value: object) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)
