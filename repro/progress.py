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
        self.total, self.done, self.failed, self.start = total, 0, 0, time.monotonic()
        self.prefix = f"{desc}: " if desc else ""

    def update(self, *, failed: bool = False) -> None:
        self.failed += failed
        self.done += not failed
        ended = self.done + self.failed
        elapsed = time.monotonic() - self.start
        left = elapsed / ended * (self.total - ended)
        failures = f", {self.failed} failed" if self.failed else ""
        say(f"{self.prefix}{self.done}/{self.total} runs done{failures}, {interval(elapsed)} "
            f"so far, ~{interval(left)} left")


class _Bar:
    """A tqdm bar of runs ended, its failures counted beside it."""

    def __init__(self, shown_bar: tqdm):
        self.bar, self.failed = shown_bar, 0

    def update(self, *, failed: bool = False) -> None:
        if failed:
            self.failed += 1
            self.bar.set_postfix_str(f"{self.failed} failed", refresh=False)
        self.bar.update()


@contextlib.contextmanager
def bar(total: int, *, desc: str | None = None, shown: bool = True) -> Iterator:
    """Runs ended: a bar on a terminal, a line per run in a log, nothing unless ``shown``.

    What it yields has ``update(failed=False)``, called once per run that ended: a failed
    one is counted as failed, never as done.
    """
    if shown and not sys.stderr.isatty():
        yield _Lines(total, desc)
        return
    with tqdm(total=total, unit="run", desc=desc, disable=not shown, file=sys.stderr,
              smoothing=0.05) as shown_bar:
        yield _Bar(shown_bar)
