"""SIGUSR1 asks a process to start no more runs: whether it has, for every part that runs them.

:func:`taking_usr1` is installed first by the command line (:func:`repro.cli.main`), so a drain
asked while a batch still plans, or between two batches of one command, is kept instead of
ending the process at once (SIGUSR1's default action); :mod:`repro.jobs` starts no run once it
is asked, and a lone ``repro run`` finishes its run, saves it, and then says it was drained.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator

_ASKED = threading.Event()


def ask(*_: object) -> None:
    """SIGUSR1's handler while :func:`taking_usr1` holds it: no run starts from now."""
    _ASKED.set()


def asked() -> bool:
    """Whether SIGUSR1 came while :func:`taking_usr1` (or a batch within it) held it."""
    return _ASKED.is_set()


@contextlib.contextmanager
def taking_usr1() -> Iterator[None]:
    """Hold SIGUSR1 for :func:`ask` while in the block, which starts and leaves undrained.

    Only the main thread takes signals: elsewhere the block changes nothing.
    """
    _ASKED.clear()
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    before = signal.signal(signal.SIGUSR1, ask)
    try:
        yield
    finally:
        signal.signal(signal.SIGUSR1, before)
        _ASKED.clear()
