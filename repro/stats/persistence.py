"""How long the population keeps a way past the barrier: what the original's count asks for.

Under ``final_each_generation`` (how the original counted Table 1) a run wins only if some
controller ENDED its evaluation past the barrier line in each of the last ``success_window``
generations. This reads each run's ``generations.parquet`` (``above_barrier``: controllers that
were past the line at some step; ``ended_above``: that ended past it) and says, per condition,
how often the population had such a controller, how many of the last generations had one, and
the longest run of consecutive generations that had one.

``python -m repro.stats.persistence ROOT PROFILE [CADENCE] [WINDOW]`` prints the table.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from repro import store
from repro.seeding import CONDITIONS


@dataclass(frozen=True)
class Persistence:
    """One run's record of controllers past the barrier line, a generation at a time.

    Attributes:
        generations: generations logged.
        above_share: share of them with a controller past the line at some step.
        ended_share: share of them with a controller that ended past the line.
        ended_last: of the last ``window`` generations, how many had one that ended past it.
        longest_streak: the most consecutive generations that each had one.

    """

    generations: int
    above_share: float
    ended_share: float
    ended_last: int
    longest_streak: int


def persistence(above: np.ndarray, ended: np.ndarray, *, window: int) -> Persistence:
    """One run's :class:`Persistence` from its per-generation counts (oldest first)."""
    above = np.asarray(above) > 0
    ended = np.asarray(ended) > 0
    streak = longest = 0
    for flag in ended:
        streak = streak + 1 if flag else 0
        longest = max(longest, streak)
    return Persistence(generations=int(ended.size), above_share=float(above.mean()),
                       ended_share=float(ended.mean()), ended_last=int(ended[-window:].sum()),
                       longest_streak=longest)


def run_persistence(path: str | Path, *, window: int) -> Persistence:
    """The :class:`Persistence` of the stored run at ``path``."""
    generations = store.read_table(path, "generations")
    return persistence(generations["above_barrier"].to_numpy(),
                       generations["ended_above"].to_numpy(), window=window)


def table(root: str | Path, *, profile: str, cadence_s: float, window: int) -> str:
    """A Markdown table, one row per condition with runs under ``root``.

    Raises:
        ValueError: no runs of that profile and cadence there.
        StoreError: a run is corrupt.
    """
    rows = ["| condition | runs | generations with a controller past the line (mean) "
            f"| ... that ended past it | of the last {window}: ended past (median, range) "
            "| longest streak of generations (median, max) |", "|---|---|---|---|---|---|"]
    by_condition: dict[str, list[Persistence]] = {c: [] for c in CONDITIONS}
    for path in store.run_dirs(root, profile=profile, cadence_s=cadence_s):
        by_condition[path.parent.name].append(run_persistence(path, window=window))
    if not any(by_condition.values()):
        raise ValueError(f"no runs of profile {profile!r} at cadence {cadence_s:g} under {root}")
    for condition, found in by_condition.items():
        if not found:
            continue
        last = [p.ended_last for p in found]
        streak = [p.longest_streak for p in found]
        rows.append(f"| {condition} | {len(found)} "
                    f"| {np.mean([p.above_share for p in found]):.1%} "
                    f"| {np.mean([p.ended_share for p in found]):.1%} "
                    f"| {np.median(last):g} ({min(last)}-{max(last)}) "
                    f"| {np.median(streak):g} ({max(streak)}) |")
    return "\n".join(rows)


def main(argv: list[str]) -> int:
    """Print :func:`table` for ``ROOT PROFILE [CADENCE] [WINDOW]``; bad input: exit status 2."""
    if len(argv) not in (2, 3, 4):
        print("usage: python -m repro.stats.persistence ROOT PROFILE [CADENCE=60] [WINDOW=20]",
              file=sys.stderr)
        return 2
    try:
        cadence = float(argv[2]) if len(argv) > 2 else 60.0
        window = int(argv[3]) if len(argv) > 3 else 20
        print(table(argv[0], profile=argv[1], cadence_s=cadence, window=window))
    except (ValueError, store.StoreError) as err:
        print(f"persistence: {err}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
