"""One run's wall time with its evaluations spread over N processes (``repro run --jobs N``).

A 300-virtual-second paper allied run, seed 0, as ``repro run --jobs N`` in a process of its
own, N = 1 and 2 in turn, three rounds: each round's ratio (N = 2 against N = 1) is measured
side by side. The split comes from the N = 1 runs' timing: physics (what spreads) against the
rest (training, the server, the clock), and from it the projection for 8 and 16 cores
(Amdahl's law, the workers' start-up left out). Peak memory is the largest process's
``ru_maxrss`` (``os.wait4`` of the command: its own and its workers'). Goal: 0.6x or less.
"""

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from repro import store
from repro.config import load_profile
from repro.experiment import Run

DURATION_S = 300.0
ROUNDS = 3


def _run(jobs: int, root: str) -> tuple[float, dict, float]:
    """Wall seconds, timing and peak RSS (MB) of one ``repro run --jobs``."""
    start = time.perf_counter()
    child = subprocess.Popen([sys.executable, "-m", "repro", "run", "--profile", "paper",
                              "--condition", "allied", "--seed", "0", "--duration",
                              str(DURATION_S), "--jobs", str(jobs), "--root", root],
                             stdout=subprocess.DEVNULL)
    _, status, usage = os.wait4(child.pid, 0)
    wall = time.perf_counter() - start
    if os.waitstatus_to_exitcode(status) != 0:
        raise RuntimeError(f"repro run --jobs {jobs} failed")
    config = load_profile("paper").replace(**{"run.duration_s": DURATION_S})
    timing = store.read_timing(Run.of(config, "allied", 0).place(root))
    return wall, timing, usage.ru_maxrss / 1024


def main() -> None:
    walls: dict[int, list[float]] = {1: [], 2: []}
    ratios, serial, physics, peaks = [], [], [], {1: [], 2: []}
    with tempfile.TemporaryDirectory() as root:
        for r in range(ROUNDS):
            for jobs in (1, 2):
                wall, timing, peak = _run(jobs, str(Path(root) / f"{r}-{jobs}"))
                walls[jobs].append(wall)
                peaks[jobs].append(peak)
                if jobs == 1:
                    physics.append(timing["physics_s"])
                    serial.append(timing["cpu_s"] - timing["physics_s"])
            ratios.append(walls[2][-1] / walls[1][-1])
    share = statistics.median(p / (p + s) for p, s in zip(physics, serial, strict=True))
    print("| N | wall s (median of 3) | N=2 / N=1 (median of the rounds' ratios) "
          "| largest process peak RSS MB |")
    print("|---|---|---|---|")
    for jobs in (1, 2):
        ratio = f"{statistics.median(ratios):.2f}x" if jobs == 2 else ""
        print(f"| {jobs} | {statistics.median(walls[jobs]):.1f} | {ratio} "
              f"| {max(peaks[jobs]):.0f} |")
    print(f"\nN = 1: physics {statistics.median(physics):.1f} CPU s, the rest "
          f"{statistics.median(serial):.1f} CPU s: {share:.0%} of the run spreads.")
    print("Projected wall time against N = 1 (Amdahl, start-up left out): "
          + ", ".join(f"{n} cores {(1 - share) + share / n:.2f}x" for n in (2, 8, 16)))


if __name__ == "__main__":
    argparse.ArgumentParser(prog="python -m benchmarks.bench_jobs",
                            description=__doc__.splitlines()[0]).parse_args()
    main()
