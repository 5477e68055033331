"""Progress of long work on stderr: a bar on a terminal, a line per run done in a log."""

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
    """Progress for a log, where a bar would be one long line: a line per run done."""

    def __init__(self, total: int, desc: str | None):
        self.total, self.done, self.start = total, 0, time.monotonic()
        self.prefix = f"{desc}: " if desc else ""

    def update(self) -> None:
        self.done += 1
        elapsed = time.monotonic() - self.start
        left = elapsed / self.done * (self.total - self.done)
        say(f"{self.prefix}{self.done}/{self.total} runs done, {interval(elapsed)} so far, "
            f"~{interval(left)} left")


@contextlib.contextmanager
def bar(total: int, *, desc: str | None = None, shown: bool = True) -> Iterator:
    """Runs done: a bar on a terminal, a line per run in a log, nothing unless ``shown``.

    What it yields has ``update()``, called once per run done.
    """
    if shown and not sys.stderr.isatty():
        yield _Lines(total, desc)
        return
    with tqdm(total=total, unit="run", desc=desc, disable=not shown, file=sys.stderr,
              smoothing=0.05) as shown_bar:
        yield shown_bar
