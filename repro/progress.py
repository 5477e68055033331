"""Progress of long work on stderr: a bar on a terminal, a line per item done in a log."""

from __future__ import annotations

import contextlib
import sys
import time
from collections.abc import Iterator

from tqdm import tqdm


def say(message: str) -> None:
    """Tell the user something on stderr, without breaking a progress bar."""
    tqdm.write(message, file=sys.stderr)


def interval(seconds: float) -> str:
    """``seconds`` as ``[H:]MM:SS``."""
    return tqdm.format_interval(seconds)


class _Lines:
    """Progress for a log, where a bar would be one long line: a line per item done."""

    def __init__(self, total: int, unit: str, desc: str | None):
        self.total, self.unit, self.done, self.start = total, unit, 0, time.monotonic()
        self.prefix = f"{desc}: " if desc else ""

    def update(self, n: int = 1) -> None:
        self.done += n
        elapsed = time.monotonic() - self.start
        left = elapsed / self.done * (self.total - self.done)
        say(f"{self.prefix}{self.done}/{self.total} {self.unit}s done, {interval(elapsed)} so "
            f"far, ~{interval(left)} left")


@contextlib.contextmanager
def bar(total: int, *, unit: str = "run", desc: str | None = None,
        shown: bool = True) -> Iterator:
    """A progress bar on a terminal, a line per item in a log, nothing unless ``shown``.

    What it yields has ``update()``, called once per item done.
    """
    if shown and not sys.stderr.isatty():
        yield _Lines(total, unit, desc)
        return
    with tqdm(total=total, unit=unit, desc=desc, disable=not shown, file=sys.stderr,
              smoothing=0.05) as shown_bar:
        yield shown_bar
