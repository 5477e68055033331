"""Real CPU seconds and peak memory of one full single-user and one allied run.

Each run is one ``repro run`` of the paper profile in a process of its own, as a user or a
batch worker runs it; its peak resident memory is that process's ``ru_maxrss`` (``os.wait4``).
The overhead is everything outside physics and training: the SimPy clock, AFPO, preference
tables, scoring and logging. Targets: overhead 10% or less of a run's CPU time, peak memory
300 MB or less.
"""

import os
import subprocess
import sys
import tempfile

from repro import store
from repro.config import load_profile
from repro.seeding import Run


def _run(condition: str, root: str) -> tuple[dict, dict, float]:
    """One ``repro run`` in a child process: its summary, its timing and its peak RSS (MB)."""
    child = subprocess.Popen([sys.executable, "-m", "repro", "run", "--profile", "paper",
                              "--condition", condition, "--seed", "0", "--root", root],
                             stdout=subprocess.DEVNULL)
    _, status, usage = os.wait4(child.pid, 0)
    child.returncode = os.waitstatus_to_exitcode(status)
    if child.returncode != 0:
        raise RuntimeError(f"repro run --condition {condition} failed ({child.returncode})")
    path = Run.of(load_profile("paper"), condition, 0).path(root)
    return store.read_summary(path), store.read_timing(path), usage.ru_maxrss / 1024


def main() -> None:
    print("| run | generations | evaluations | CPU s | physics s | training s | overhead "
          "| peak RSS MB |")
    print("|---|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as root:
        for condition in ("single", "allied"):
            summary, timing, peak_mb = _run(condition, root)
            overhead = timing["cpu_s"] - timing["physics_s"] - timing["training_s"]
            print(f"| {condition} seed 0 | {summary['generations']} | {summary['evaluations']} "
                  f"| {timing['cpu_s']:.1f} | {timing['physics_s']:.1f} "
                  f"| {timing['training_s']:.1f} | {overhead / timing['cpu_s']:.1%} "
                  f"| {peak_mb:.0f} |", flush=True)


if __name__ == "__main__":
    main()
