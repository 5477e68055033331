"""`make smoke`: the installed package works, end to end, in well under a minute.

Five steps, each a command in a process of its own as a user would type it, stopping at the
first that fails:

1. ``import repro``;
2. one short run (the quick profile of the tests, 30 virtual seconds, allied) into a temporary
   root;
3. its replay, which must print ``identical``;
4. Table 1 of the paper profile rebuilt from the committed ``results/`` without making a run
   (``repro table1 --saved-only``), which must be the bytes of the committed table1.md and
   table1.csv;
5. ``repro --help``.

A step that fails (a nonzero exit, the wrong output, more than ``TIMEOUT_S``) is named in one
line on stderr with its reason, and the check exits 1. It takes no arguments (exit 2 for any).

    python -m benchmarks.smoke    # make smoke
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

from repro.cli.options import Parser

TOP = Path(__file__).parents[1]
QUICK = TOP / "tests" / "data" / "quick.toml"
TABLE = TOP / "results" / "paper" / "cadence=60"  # the committed Table 1 it must rebuild
REPRO = [sys.executable, "-m", "repro"]  # the command line, as the venv's `repro` runs it
TIMEOUT_S = 120  # a step that takes longer has hung: the whole check takes about 15 s


class Failed(Exception):
    """A step failed; the message says why, in one line."""


def command(args: list[str]) -> str:
    """Run ``args`` and return its stdout; raise Failed on a nonzero exit or a timeout."""
    try:
        done = subprocess.run(args, capture_output=True, text=True, timeout=TIMEOUT_S,
                              stdin=subprocess.DEVNULL)
    except subprocess.TimeoutExpired:
        raise Failed(f"took more than {TIMEOUT_S} s") from None
    if done.returncode != 0:
        lines = done.stderr.strip().splitlines() or ["(nothing on stderr)"]
        raise Failed(f"exit status {done.returncode}: {lines[-1]}")
    return done.stdout


def steps(root: Path) -> list[tuple[str, Callable[[], None]]]:
    """The checks in order, each a name and a call that raises Failed; runs go under root."""
    run = root / "runs"
    run_dir = run / "quick" / "cadence=10" / "allied" / "seed=0000"
    out = root / "table1"

    def replay() -> None:
        said = command([*REPRO, "replay", str(run_dir), "--jobs", "1"]).strip()
        if said != "identical":
            raise Failed(f"said {said.splitlines()[-1] if said else 'nothing'!r}, "
                         "not 'identical'")

    def table1() -> None:
        command([*REPRO, "table1", "--profile", "paper", "--runs", "30", "--results",
                 str(TOP / "results"), "--saved-only", "--out", str(out)])
        for name in ("table1.md", "table1.csv"):
            made = out / name
            if not made.is_file() or made.read_bytes() != (TABLE / name).read_bytes():
                raise Failed(f"{name} is not the committed {TABLE / name}")

    def help_() -> None:
        if not command([*REPRO, "--help"]).startswith("usage: repro"):
            raise Failed("printed no usage")

    return [
        ("import", lambda: command([sys.executable, "-c", "import repro"])),
        ("run", lambda: command([*REPRO, "run", "--profile", str(QUICK), "--condition",
                                 "allied", "--seed", "0", "--duration", "30", "--jobs", "1",
                                 "--root", str(run)])),
        ("replay", replay),
        ("table1", table1),
        ("help", help_),
    ]


def main(argv: list[str] | None = None) -> int:
    """Run every step; 0 if all passed, 1 (one line on stderr) at the first that failed."""
    Parser(prog="python -m benchmarks.smoke", description=__doc__.split("\n\n")[0]).parse_args(argv)
    start = time.monotonic()
    with tempfile.TemporaryDirectory(prefix="repro-smoke-") as root:
        for name, check in steps(Path(root)):
            began = time.monotonic()
            try:
                check()
            except Failed as failure:
                print(f"smoke: {name} failed: {failure}", file=sys.stderr)
                return 1
            print(f"smoke: {name} ok ({time.monotonic() - began:.1f} s)")
    print(f"smoke: all passed in {time.monotonic() - start:.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
