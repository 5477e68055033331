"""Runs made and replayed as a user makes them: the same bytes with any --jobs, under load.

In the spirit of Gymnasium's determinism checker, for whole runs: each (condition, seed) is
made once per ``--jobs`` value (separate roots) with ``repro run``, with a busy process on a
core beside it, and then replayed (``repro replay``, the last ``--jobs``). Every file a run
writes except ``timing.json`` (real CPU seconds) must be the same bytes in every copy, and
the replay must say ``identical``. A copy that differs is named with what differs.

Bad input (seeds, jobs or conditions that name nothing, a profile that cannot be loaded) is
one line and exit status 2 before any run: a check that would check nothing fails. SIGINT,
SIGTERM and SIGHUP stop the check with the busy process and the run in flight (exit 128 + the
signal's number), and both die with it even when it is killed outright (Linux).

    python -m benchmarks.determinism           # quick profile, 24 runs (make determinism)
    python -m benchmarks.determinism --profile paper --conditions allied --seeds 17
"""

from __future__ import annotations

import argparse
import contextlib
import ctypes
import math
import os
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import pyarrow.parquet as pq

from repro import difference
from repro.cli.options import Parser
from repro.errors import ReproError
from repro.experiment import CONDITIONS
from repro.names import RESULT_SUFFIX, TIMING

QUICK = Path(__file__).parents[1] / "tests" / "data" / "quick.toml"
MAX_SEEDS = 10_000  # more is a typo: a run takes seconds to minutes
STOPS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)  # each stops the check and its children
GRACE_S = 10  # a run told to stop (SIGTERM) is killed if it has not after this long
_PR_SET_PDEATHSIG = 1  # linux/prctl.h


class Stopped(KeyboardInterrupt):
    """A stop signal (SIGTERM, SIGHUP), raised in the main thread to unwind like Ctrl-C."""

    def __init__(self, signum: int):
        super().__init__(signum)
        self.signum = signum


def _on_stop(signum: int, _frame: object) -> None:
    raise Stopped(signum)


def _dies_with_parent(signum: int) -> Callable[[], None]:
    """A ``preexec_fn``: the child gets ``signum`` when this process dies (Linux; else none)."""
    parent = os.getpid()

    def arm() -> None:
        with contextlib.suppress(OSError, AttributeError):
            ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, signum, 0, 0, 0)
        if os.getppid() != parent:  # the parent died before the call: go now
            os._exit(1)

    return arm


def _repro(*argv: str) -> subprocess.CompletedProcess:
    """``repro argv`` in a process of its own, stopped (SIGTERM, then SIGKILL) if this one is."""
    with subprocess.Popen([sys.executable, "-m", "repro", *argv], stdout=subprocess.PIPE,
                          stderr=subprocess.PIPE, text=True,
                          preexec_fn=_dies_with_parent(signal.SIGTERM)) as process:
        try:
            out, err = process.communicate()
        except BaseException:  # a stop, an error: the run must not outlive the check
            process.terminate()
            try:
                process.wait(timeout=GRACE_S)
            except subprocess.TimeoutExpired:
                process.kill()
            raise
    return subprocess.CompletedProcess(process.args, process.returncode, out, err)


@contextlib.contextmanager
def busy(on: bool) -> Iterator[None]:
    """A process spinning on one core for as long as the block lasts (if ``on``).

    It is killed when the block ends however it ends, and by the kernel if this process dies
    without ending it (Linux).
    """
    spinner = (subprocess.Popen([sys.executable, "-c", "while True: pass"],
                                preexec_fn=_dies_with_parent(signal.SIGKILL)) if on else None)
    try:
        yield
    finally:
        if spinner is not None:
            spinner.kill()
            spinner.wait()


def files(run_dir: Path) -> dict[str, bytes]:
    """Every file of a run but its real timing, by name."""
    return {f.name: f.read_bytes() for f in sorted(run_dir.iterdir()) if f.name != TIMING}


def differences(a: Path, b: Path) -> list[str]:
    """What differs between two copies of one run, a line per file."""
    left, right = files(a), files(b)
    lines = []
    for name in sorted({*left, *right}):
        if left.get(name) == right.get(name):
            continue
        if name.endswith(RESULT_SUFFIX) and name in left and name in right:
            said = difference.describe(name.removesuffix(RESULT_SUFFIX), pq.read_table(a / name),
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
            said = done.stderr.strip().splitlines()
            return [f"repro run --jobs {n} failed (exit status {done.returncode}): "
                    f"{said[-1] if said else 'it said nothing'}"]
        made.append(next((root / f"jobs={n}").glob(f"*/*/{condition}/seed={seed:04d}")))
    problems = [f"--jobs {n}: {line}" for n, path in zip(jobs[1:], made[1:], strict=True)
                for line in differences(made[0], path)]
    replayed = _repro("replay", str(made[0]), "--jobs", str(jobs[-1]))
    if replayed.returncode != 0 or replayed.stdout.strip() != "identical":
        problems.append(f"replay --jobs {jobs[-1]}: {replayed.stdout.strip()} "
                        f"{replayed.stderr.strip()[-300:]}")
    return problems


def arguments(argv: list[str] | None) -> argparse.Namespace:
    """The check's arguments, each refused in one line (exit 2) if it would check nothing."""
    p = Parser(prog="python -m benchmarks.determinism", description=__doc__,
               formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--profile", default=str(QUICK), help="profile name or .toml (the tests' "
                   "quick profile)")
    p.add_argument("--conditions", type=conditions, default=CONDITIONS,
                   help=f"of {', '.join(CONDITIONS)} ({','.join(CONDITIONS)})")
    p.add_argument("--seeds", type=seeds, default=seeds("0-7"),
                   help="e.g. 17 or 0-7 or 3,17 (0-7)")
    p.add_argument("--jobs", type=jobs, default=jobs("1,2,3"),
                   help="the --jobs of each copy, each at least 1 (1,2,3)")
    p.add_argument("--duration", type=duration,
                   help="virtual seconds of each run (the profile's)")
    p.add_argument("--no-busy", action="store_true", help="no busy process beside the runs")
    p.add_argument("--root", type=Path, help="where the copies go (a temporary directory)")
    args = p.parse_args(argv)
    from repro.config import load_profile

    try:
        load_profile(args.profile)
    except ReproError as err:
        p.error(f"--profile {args.profile}: {' '.join(str(err).split())}")
    return args


def main(argv: list[str] | None = None) -> int:
    """Check every (condition, seed); print a line each and the count; 1 if any differed.

    A stop signal ends the check at once, with its children: exit status 128 + its number.
    """
    args = arguments(argv)
    before = {signum: signal.signal(signum, _on_stop) for signum in STOPS[1:]}
    try:
        return _check_all(args)
    except KeyboardInterrupt as stop:
        signum = getattr(stop, "signum", signal.SIGINT)
        print(f"determinism: stopped ({signal.Signals(signum).name}); the check is not "
              f"complete", file=sys.stderr)
        return 128 + signum
    finally:
        for signum, handler in before.items():
            signal.signal(signum, handler)


def _check_all(args: argparse.Namespace) -> int:
    jobs_text = ",".join(map(str, args.jobs))
    cases = [(c, s) for c in args.conditions for s in args.seeds]
    failed = 0
    with contextlib.ExitStack() as stack:
        root = args.root or Path(stack.enter_context(tempfile.TemporaryDirectory()))
        stack.enter_context(busy(not args.no_busy))
        for k, (condition, seed) in enumerate(cases, 1):
            start = time.perf_counter()
            problems = check(args.profile, condition, seed, args.jobs,
                             root / f"{condition}-{seed}", args.duration)
            failed += bool(problems)
            verdict = "identical" if not problems else "DIFFERS"
            print(f"[{k}/{len(cases)}] {condition} seed {seed}, --jobs {jobs_text} and replay: "
                  f"{verdict} ({time.perf_counter() - start:.0f} s)", flush=True)
            for line in problems:
                print(f"    {line}", flush=True)
    print(f"{len(cases) - failed} of {len(cases)} runs identical across --jobs {jobs_text} and "
          f"their replays{'' if args.no_busy else ', a busy core beside them'}")
    return 1 if failed else 0


def seeds(text: str) -> list[int]:
    """--seeds: seeds and spans (``17``, ``0-7``, ``3,17``), at least one, none repeated."""
    found: list[int] = []
    for part in text.split(","):
        first, dash, last = part.strip().partition("-")
        try:
            span = range(int(first), int(last if dash else first) + 1)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{part!r} is not a seed or a span of seeds such "
                                             f"as 0-7") from None
        if int(first) < 0 or not span:
            raise argparse.ArgumentTypeError(f"{part!r} names no seed (seeds are 0 or more, a "
                                             f"span ascends)")
        if len(found) + len(span) > MAX_SEEDS:
            raise argparse.ArgumentTypeError(f"{text!r} names more than {MAX_SEEDS} seeds")
        found += span
    if len(set(found)) != len(found):
        raise argparse.ArgumentTypeError(f"{text!r} names a seed twice")
    return found


def jobs(text: str) -> list[int]:
    """--jobs: the --jobs of each copy, whole numbers of at least 1."""
    try:
        values = [int(part) for part in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be whole numbers such as 1,2,3, got "
                                         f"{text!r}") from None
    if min(values) < 1:
        raise argparse.ArgumentTypeError(f"each must be at least 1, got {text!r}")
    return values


def conditions(text: str) -> tuple[str, ...]:
    """--conditions: conditions of the experiment, each once."""
    names = tuple(dict.fromkeys(part.strip() for part in text.split(",")))
    if unknown := [name for name in names if name not in CONDITIONS]:
        raise argparse.ArgumentTypeError(f"unknown condition {unknown[0]!r} (known: "
                                         f"{', '.join(CONDITIONS)})")
    return names


def duration(text: str) -> str:
    """--duration: a finite number of virtual seconds > 0, passed on as given."""
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"must be a finite number of seconds > 0, got {text!r}")
    return text


if __name__ == "__main__":
    sys.exit(main())
