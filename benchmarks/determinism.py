"""Runs made and replayed as a user makes them: the same bytes with any --jobs, under load.

In the spirit of Gymnasium's determinism checker, for whole runs: each (condition, seed) is
made once per ``--jobs`` value (separate roots) with ``repro run``, with a busy process on a
core beside it, and then replayed (``repro replay``, the last ``--jobs``). Every file a run
writes except ``timing.json`` (real CPU seconds) must be the same bytes in every copy, and
the replay must say ``identical``. A copy that differs is named with what differs.

    python -m benchmarks.determinism           # quick profile, 24 runs (make determinism)
    python -m benchmarks.determinism --profile paper --conditions allied --seeds 17
"""

from __future__ import annotations

import argparse
import contextlib
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

import pyarrow.parquet as pq

from repro import difference

QUICK = Path(__file__).parents[1] / "tests" / "data" / "quick.toml"


def _repro(*argv: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "repro", *argv], capture_output=True, text=True)


@contextlib.contextmanager
def busy(on: bool) -> Iterator[None]:
    """A process spinning on one core for as long as the block lasts (if ``on``)."""
    spinner = (subprocess.Popen([sys.executable, "-c", "while True: pass"]) if on else None)
    try:
        yield
    finally:
        if spinner is not None:
            spinner.kill()
            spinner.wait()


def files(run_dir: Path) -> dict[str, bytes]:
    """Every file of a run but its real timing, by name."""
    return {f.name: f.read_bytes() for f in sorted(run_dir.iterdir()) if f.name != "timing.json"}


def differences(a: Path, b: Path) -> list[str]:
    """What differs between two copies of one run, a line per file."""
    left, right = files(a), files(b)
    lines = []
    for name in sorted({*left, *right}):
        if left.get(name) == right.get(name):
            continue
        if name.endswith(".parquet") and name in left and name in right:
            said = difference.describe(name.removesuffix(".parquet"), pq.read_table(a / name),
                                       pq.read_table(b / name))
            lines.append(said or f"{name}: the same data, other bytes (metadata)")
        else:
            lines.append(f"{name}: {'missing' if name not in right else 'extra'} in {b}")
    return lines


def check(profile: str, condition: str, seed: int, jobs: list[int], root: Path,
          duration: str | None) -> list[str]:
    """Make one run once per ``jobs`` value and replay it; what differed (empty: nothing)."""
    made = []
    for n in jobs:
        argv = ["run", "--profile", profile, "--condition", condition, "--seed", str(seed),
                "--jobs", str(n), "--root", str(root / f"jobs={n}")]
        done = _repro(*argv, *(["--duration", duration] if duration else []))
        if done.returncode != 0:
            return [f"repro run --jobs {n} failed: {done.stderr.strip().splitlines()[-1:]}"]
        made.append(next((root / f"jobs={n}").glob(f"*/*/{condition}/seed={seed:04d}")))
    problems = [f"--jobs {n}: {line}" for n, path in zip(jobs[1:], made[1:], strict=True)
                for line in differences(made[0], path)]
    replayed = _repro("replay", str(made[0]), "--jobs", str(jobs[-1]))
    if replayed.returncode != 0 or replayed.stdout.strip() != "identical":
        problems.append(f"replay --jobs {jobs[-1]}: {replayed.stdout.strip()} "
                        f"{replayed.stderr.strip()[-300:]}")
    return problems


def main(argv: list[str] | None = None) -> int:
    """Check every (condition, seed); print a line each and the count; 1 if any differed."""
    p = argparse.ArgumentParser(prog="python -m benchmarks.determinism", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--profile", default=str(QUICK), help="profile name or .toml (the tests' "
                   "quick profile)")
    p.add_argument("--conditions", default="single,allied,opposing")
    p.add_argument("--seeds", default="0-7", help="e.g. 17 or 0-7 or 3,17 (0-7)")
    p.add_argument("--jobs", default="1,2,3", help="the --jobs of each copy (1,2,3)")
    p.add_argument("--duration", help="virtual seconds of each run (the profile's)")
    p.add_argument("--no-busy", action="store_true", help="no busy process beside the runs")
    p.add_argument("--root", type=Path, help="where the copies go (a temporary directory)")
    args = p.parse_args(argv)
    seeds = [s for part in args.seeds.split(",") for s in _span(part)]
    jobs = [int(n) for n in args.jobs.split(",")]
    cases = [(c, s) for c in args.conditions.split(",") for s in seeds]
    failed = 0
    with contextlib.ExitStack() as stack:
        root = args.root or Path(stack.enter_context(tempfile.TemporaryDirectory()))
        stack.enter_context(busy(not args.no_busy))
        for k, (condition, seed) in enumerate(cases, 1):
            start = time.perf_counter()
            problems = check(args.profile, condition, seed, jobs, root / f"{condition}-{seed}",
                             args.duration)
            failed += bool(problems)
            verdict = "identical" if not problems else "DIFFERS"
            print(f"[{k}/{len(cases)}] {condition} seed {seed}, --jobs {args.jobs} and replay: "
                  f"{verdict} ({time.perf_counter() - start:.0f} s)", flush=True)
            for line in problems:
                print(f"    {line}", flush=True)
    print(f"{len(cases) - failed} of {len(cases)} runs identical across --jobs {args.jobs} and "
          f"their replays{'' if args.no_busy else ', a busy core beside them'}")
    return 1 if failed else 0


def _span(part: str) -> range:
    first, _, last = part.partition("-")
    return range(int(first), int(last or first) + 1)


if __name__ == "__main__":
    sys.exit(main())
