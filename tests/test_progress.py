"""Progress on stderr: a run's bar on a real terminal (a pty) and its estimate of time left."""

import os
import pty
import re
import select
import subprocess
import sys
import time

import pytest
from testdata import QUICK, TOP

from repro import progress

ESTIMATE = re.compile(rb"~(\d+):(\d\d) left")


def _read_with_times(argv: list[str], tmp_path) -> list[tuple[float, bytes]]:
    """Run ``argv`` with a new pty as its terminal, never sized (0 x 0, as ``pty`` makes it);
    each chunk of its output with the time it arrived."""
    ours, theirs = pty.openpty()
    env = {**{k: v for k, v in os.environ.items() if k not in ("COLUMNS", "LINES")},
           "PYTHONPATH": str(TOP)}
    process = subprocess.Popen(argv, stdin=theirs, stdout=theirs, stderr=theirs, cwd=tmp_path,
                               env=env, close_fds=True)
    os.close(theirs)
    chunks = []
    try:
        while True:
            ready, _, _ = select.select([ours], [], [], 120)
            if not ready:
                raise AssertionError(f"no output for 120 s: {chunks[-3:]}")
            try:
                data = os.read(ours, 4096)
            except OSError:  # EIO: the other end closed
                break
            if not data:
                break
            chunks.append((time.monotonic(), data))
    finally:
        os.close(ours)
        assert process.wait(timeout=60) == 0, chunks[-3:]
    return chunks


@pytest.mark.slow
def test_a_run_on_a_terminal_shows_its_bar_as_it_goes_and_a_fair_first_estimate(tmp_path):
    argv = [sys.executable, "-m", "repro", "run", "--profile", str(QUICK), "--condition",
            "single", "--seed", "2", "--jobs", "1", "--duration", "180", "--root", "runs"]
    chunks = _read_with_times(argv, tmp_path)
    summary = next(t for t, data in chunks if b"profile: quick" in data)
    bars = [(t, data) for t, data in chunks if b" virtual s [" in data and t < summary]
    shown = {int(m) for _, data in bars for m in re.findall(rb"(\d+)/180 virtual s", data)}
    assert len(shown) >= 10, bars[:3]  # the bar moved, many times, before the run ended
    first, data = next((t, data) for t, data in bars if ESTIMATE.search(data))
    minutes, seconds = ESTIMATE.search(data).groups()
    estimate, taken = int(minutes) * 60 + int(seconds), summary - first
    assert taken / 2 <= estimate <= 2 * taken, (estimate, taken)


def test_a_terminal_that_says_it_has_no_size_gets_one(monkeypatch):
    """tqdm draws nothing on a terminal of 0 x 0: the bar is given a size there, not elsewhere."""
    sizes = iter([os.terminal_size((0, 0)), os.terminal_size((120, 40))])
    monkeypatch.setattr(progress.os, "get_terminal_size", lambda fd: next(sizes))
    assert progress._shape() == {"ncols": progress.WIDTH, "nrows": progress.LINES}
    assert progress._shape() == {}


def test_the_pace_is_timed_from_the_second_generation_on(monkeypatch):
    """Start-up and the wait for the first answer are left out: the first generation takes
    10 s of real time, the wait passes 60 virtual s in none, then 1 virtual s takes 0.5 s."""
    now = iter([10.0, 10.0, 12.0, 14.0])
    monkeypatch.setattr(progress.time, "monotonic", lambda: next(now))
    pace = progress.Pace(100.0)
    assert pace.left(5.0) is None  # generation 0: start-up
    assert pace.left(65.0) is None  # generation 1: after the free wait
    assert pace.left(69.0) == pytest.approx(0.5 * 31)
    assert pace.left(73.0) == pytest.approx(0.5 * 27)
