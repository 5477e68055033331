"""SIGUSR1 asks a process to start no more runs: whether it has, for every part that runs them.

:func:`taking_usr1` is installed first by the command line (:func:`repro.cli.main`), so a drain
asked while a batch still plans, or between two batches of one command, is kept instead of
ending the process at once (SIGUSR1's default action). A batch (:mod:`repro.jobs`) takes it too
when it runs alone, and is told of a drain by :func:`telling`; it starts no run once asked, and
a lone ``repro run`` finishes its run, saves it, and then says it was drained.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Callable, Iterator

_ASKED = threading.Event()
_LISTENERS: list[Callable[[], None]] = []


def ask(*_: object) -> None:
    """SIGUSR1's handler while :func:`taking_usr1` holds it: no run starts from now."""
    _ASKED.set()
    for listener in tuple(_LISTENERS):
        listener()


def asked() -> bool:
    """Whether SIGUSR1 came while :func:`taking_usr1` held it."""
    return _ASKED.is_set()


@contextlib.contextmanager
def taking_usr1() -> Iterator[None]:
    """Hold SIGUSR1 for :func:`ask` while in the block, which starts and leaves undrained.

    Within a block that holds it already, the block changes nothing (a drain asked before is
    kept); only the main thread takes signals, so elsewhere it changes nothing either.
    """
    if (threading.current_thread() is not threading.main_thread()
            or signal.getsignal(signal.SIGUSR1) is ask):
        yield
        return
    _ASKED.clear()
    before = signal.signal(signal.SIGUSR1, ask)
    try:
        yield
    finally:
        signal.signal(signal.SIGUSR1, before)
        _ASKED.clear()


@contextlib.contextmanager
def telling(listener: Callable[[], None]) -> Iterator[None]:
    """Call ``listener`` from the handler on each drain asked while in the block.

    It runs in the signal handler, so it must not wait for a lock the main thread may hold.
    """
    _LISTENERS.append(listener)
    try:
        yield
    finally:
        _LISTENERS.remove(listener)
