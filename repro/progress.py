"""Progress of long work on stderr: a bar on a terminal, lines in a log.

A batch counts runs ended (:func:`bar`); one run shows its virtual clock (:func:`run_progress`),
with the real time it has left, estimated by :class:`Pace`.
"""

from __future__ import annotations

import contextlib
import os
import sys
import time
from collections.abc import Callable, Iterator

from tqdm import tqdm

WIDTH, LINES = 80, 24  # a bar's terminal size where the terminal says it has none
RUN_BAR = "{l_bar}{bar}| {n:.0f}/{total:.0f} virtual s [{elapsed}{postfix}]"

Told = Callable[[int, int], None]  # the server's per-generation callback: (generation, virtual us)


def say(message: str) -> None:
    """Tell the user something on stderr, without breaking a progress bar."""
    tqdm.write(message, file=sys.stderr)


def interval(seconds: float) -> str:
    """``seconds`` as ``[H:]MM:SS``."""
    return tqdm.format_interval(seconds)


def _shape() -> dict[str, int]:
    """A text bar's size where the terminal says it has none (a pty never sized), else {}.

    tqdm takes the size from the terminal, less one each way; from one of 0 x 0 that is
    negative, and it draws nothing at all. Elsewhere tqdm asks the terminal itself ({}).
    """
    try:
        size = os.get_terminal_size(sys.stderr.fileno())
    except (OSError, ValueError):
        return {}
    return {} if size.columns and size.lines else {"ncols": WIDTH, "nrows": LINES}


class Pace:
    """The real time a run has left, from the pace of its virtual clock so far.

    A run's first generation holds its start-up (imports, compiling, the whole first
    population), and the server's wait for the first answer passes virtual time at no real
    cost; so the pace is measured from the second generation's report on, and the third is the
    first to have an estimate.
    """

    def __init__(self, total_s: float):
        self.total_s, self.reports, self.since = total_s, 0, (0.0, 0.0)

    def left(self, now_s: float) -> float | None:
        """Told of a generation logged at virtual ``now_s``: real seconds left (None: not yet)."""
        real_s, self.reports = time.monotonic(), self.reports + 1
        if self.reports <= 2:
            self.since = (real_s, now_s)  # the second report: the pace is timed from here
            return None
        spent, passed = real_s - self.since[0], now_s - self.since[1]
        return spent / passed * (self.total_s - now_s) if passed > 0 else None


def _left(seconds: float | None) -> str:
    """An estimate of time left as a bar and a log line show it."""
    return "? left" if seconds is None else f"~{interval(seconds)} left"


@contextlib.contextmanager
def run_bar(total_s: float, *, widget: bool = False) -> Iterator[Told]:
    """A run's virtual time as a bar, with the time left and its generation.

    Yields the server's per-generation callback. ``widget``: tqdm.auto's bar (in a notebook
    its widget); else a text bar on stderr.
    """
    if widget:
        from tqdm.auto import tqdm as kind
    else:
        kind = tqdm
    pace = Pace(total_s)
    with kind(total=total_s, unit="virtual s", file=sys.stderr, leave=False,
              bar_format=RUN_BAR, **({} if widget else _shape())) as shown:
        def told(generation: int, now_us: int) -> None:
            now_s = min(now_us / 1e6, total_s)
            shown.set_postfix_str(f"{_left(pace.left(now_s))}, generation {generation}",
                                  refresh=False)
            shown.update(now_s - shown.n)

        yield told


@contextlib.contextmanager
def run_lines(total_s: float) -> Iterator[Told]:
    """A run's virtual time for a log: a line at each tenth, with the real time so far and left.

    Yields the server's per-generation callback.
    """
    start, tenths, pace = time.monotonic(), [0], Pace(total_s)

    def logged(generation: int, now_us: int) -> None:
        now_s = min(now_us / 1e6, total_s)
        left = pace.left(now_s)
        if int(now_s / total_s * 10) > tenths[0]:
            tenths[0] = int(now_s / total_s * 10)
            say(f"generation {generation}, {now_us / 1e6:.0f}/{total_s:g} virtual s, "
                f"{interval(time.monotonic() - start)} so far, {_left(left)}")

    yield logged


def run_progress(total_s: float) -> contextlib.AbstractContextManager[Told]:
    """A run's progress on stderr: :func:`run_bar` on a terminal, :func:`run_lines` in a log."""
    return run_bar(total_s) if sys.stderr.isatty() else run_lines(total_s)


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
              smoothing=0.05, **_shape()) as shown_bar:
        yield _Bar(shown_bar)
