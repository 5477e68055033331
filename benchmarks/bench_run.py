"""Real CPU seconds and peak memory of full runs: single and allied, then allied in libm.

Each run is one ``repro run --jobs 1`` of the paper profile (the last one with
``models.arithmetic = "libm"``, as every run before session 5, under a name of its own as the
command line asks of a changed profile, so with its own seeds) in a process of its own, as a
user or a batch worker runs it; its peak resident memory is that process's ``ru_maxrss``
(``os.wait4``).
The overhead is everything outside physics and training: the SimPy clock, AFPO, preference
tables, scoring and logging. Targets: overhead 10% or less of a run's CPU time, peak memory
300 MB or less.
"""

import argparse
import os
import subprocess
import sys
import tempfile
from pathlib import Path

from repro import store
from repro.config import load_profile
from repro.experiment import Run

LIBM = 'extends = "paper"\nname = "paper_libm_bench"\n[models]\narithmetic = "libm"\n'


def _run(profile: str, condition: str, root: str) -> tuple[dict, dict, float]:
    """One ``repro run`` in a child process: its summary, its timing and its peak RSS (MB)."""
    child = subprocess.Popen([sys.executable, "-m", "repro", "run", "--profile", profile,
                              "--condition", condition, "--seed", "0", "--root", root,
                              "--jobs", "1"],
                             stdout=subprocess.DEVNULL)
    _, status, usage = os.wait4(child.pid, 0)
    child.returncode = os.waitstatus_to_exitcode(status)
    if child.returncode != 0:
        raise RuntimeError(f"repro run --profile {profile} --condition {condition} failed "
                           f"({child.returncode})")
    path = Run.of(load_profile(profile), condition, 0).place(root)
    return store.read_summary(path), store.read_timing(path), usage.ru_maxrss / 1024


def main() -> None:
    print("| run | generations | evaluations | CPU s | physics s | training s | overhead "
          "| peak RSS MB |")
    print("|---|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as root:
        libm = Path(root) / "libm.toml"
        libm.write_text(LIBM)
        for label, profile, condition in (("paper", "paper", "single"),
                                          ("paper", "paper", "allied"),
                                          ("paper in libm", str(libm), "allied")):
            summary, timing, peak_mb = _run(profile, condition, str(Path(root) / label))
            overhead = timing["cpu_s"] - timing["physics_s"] - timing["training_s"]
            print(f"| {label}: {condition} seed 0 | {summary['generations']} "
                  f"| {summary['evaluations']} "
                  f"| {timing['cpu_s']:.1f} | {timing['physics_s']:.1f} "
                  f"| {timing['training_s']:.1f} | {overhead / timing['cpu_s']:.1%} "
                  f"| {peak_mb:.0f} |", flush=True)


if __name__ == "__main__":
    argparse.ArgumentParser(prog="python -m benchmarks.bench_run",
                            description=__doc__.splitlines()[0]).parse_args()
    main()
