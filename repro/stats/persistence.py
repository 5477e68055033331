"""How long the population keeps a way past the barrier: what the original's count asks for.

Under ``final_each_generation`` (how the original counted Table 1) a run wins only if some
controller ENDED its evaluation past the barrier line in each of the last ``success_window``
generations. This reads each run's ``generations.parquet`` (``above_barrier``: controllers that
were past the line at some step; ``ended_above``: that ended past it) and says, per condition,
how often the population had such a controller, how many of the last generations had one, and
the longest run of consecutive generations that had one.

Runs that log their endings (``run.log_endings``, ``endings.parquet``) also say how each streak
ended (:func:`streak_ends`): in the step after its last generation, what removed the last
controllers that had ended past the line. Each was dominated (a rival at least as fit, fu x
sigma, and no older); its nearest dominator (the least fit of them) either had a higher fu
(fitness beat it), or a lower fu and a higher sigma (the score beat it); or nothing dominated it
and it was the least fit of an all-non-dominated population, replaced by the random genome.

``repro persistence ROOT --profile P`` prints the tables.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from repro import results_tree, store
from repro.errors import InputError
from repro.experiment import Cell
from repro.summary import longest_streak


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
    return Persistence(generations=int(ended.size), above_share=_share(above),
                       ended_share=_share(ended), ended_last=int(ended[-window:].sum()),
                       longest_streak=longest_streak(ended))


def _share(flags: np.ndarray) -> float:
    """The share of ``flags`` set; NaN, without a warning, for a run of no generation."""
    return float(flags.mean()) if flags.size else float("nan")


def _percent(shares: list[float]) -> str:
    """The mean share over the runs that made a generation, as a percentage; "-" if none did."""
    made = [s for s in shares if not math.isnan(s)]
    return f"{np.mean(made):.1%}" if made else "-"


def run_persistence(path: str | Path, *, window: int) -> Persistence:
    """The :class:`Persistence` of the stored run at ``path``."""
    generations = store.read_table(path, "generations")
    return persistence(generations["above_barrier"].to_numpy(),
                       generations["ended_above"].to_numpy(), window=window)


@dataclass(frozen=True)
class StreakEnd:
    """How one removal ended a streak: the holder and its nearest dominator (None: none).

    Attributes:
        by: ``"fu"`` (the dominator was fitter unscaled), ``"sigma"`` (less fit, but scored
            higher) or ``"none"`` (nothing dominated it).
        fu_gap: the dominator's fu minus the holder's (NaN for ``"none"``).
        sigma_gap: the dominator's sigma minus the holder's (NaN for ``"none"``).
        dominator_ended: whether the dominator had ended past the line too.

    """

    by: str
    fu_gap: float
    sigma_gap: float
    dominator_ended: bool


def streak_ends(ended: np.ndarray, endings: list[dict]) -> list[StreakEnd]:
    """The removals that ended each streak of generations with a controller past the line.

    Args:
        ended: per generation, how many controllers had ended past the line (oldest first).
        endings: the run's ``endings`` rows.

    Returns:
        One :class:`StreakEnd` per holder removed in the step after a streak's last generation
        (the streak's last holders), in order.

    """
    ended = np.asarray(ended) > 0
    last = {g for g in range(ended.size - 1) if ended[g] and not ended[g + 1]}
    out = []
    for row in endings:
        if row["generation"] not in last or row["holders_kept"]:
            continue
        if row["nearest_id"] is None:
            out.append(StreakEnd("none", float("nan"), float("nan"), False))
            continue
        fu_gap = row["nearest_fu"] - row["holder_fu"]
        out.append(StreakEnd("fu" if fu_gap >= 0 else "sigma", fu_gap,
                             row["nearest_sigma"] - row["holder_sigma"],
                             bool(row["nearest_ended"])))
    return out


def run_streak_ends(path: str | Path) -> list[StreakEnd] | None:
    """The :func:`streak_ends` of a stored run, None if it did not log its endings."""
    extras = store.read_extras(path)
    if "endings" not in extras:
        return None
    generations = store.read_table(path, "generations")
    return streak_ends(generations["ended_above"].to_numpy(), extras["endings"].to_pylist())


def endings_table(root: str | Path, cell: Cell, *,
                  config_sha256: str | None = None) -> str | None:
    """A Markdown table of how streaks ended, per condition; None if no run logged endings."""
    runs = {c: [run_streak_ends(path) for path in paths] for c, paths in
            results_tree.runs_by_condition(root, cell, config_sha256=config_sha256).items()}
    if all(ends is None for found in runs.values() for ends in found):
        return None  # no run logged its endings
    by_condition = {c: [e for ends in found if ends is not None for e in ends]
                    for c, found in runs.items()}
    rows = ["| condition | streak ends | by a fitter rival (fu) | by a better-scored rival "
            "(lower fu, higher sigma) | by nothing (least fit, replaced) | rival past the line "
            "| fu gap, median | sigma gap, median |", "|---|---|---|---|---|---|---|---|"]
    for condition, ends in by_condition.items():
        if not ends:
            continue
        count = {by: sum(e.by == by for e in ends) for by in ("fu", "sigma", "none")}
        dominated = [e for e in ends if e.by != "none"]
        gaps = (f"{np.median([e.fu_gap for e in dominated]):+.3g} "
                f"| {np.median([e.sigma_gap for e in dominated]):+.3g}") if dominated else "- | -"
        rows.append(f"| {condition} | {len(ends)} | {count['fu']} | {count['sigma']} "
                    f"| {count['none']} | {sum(e.dominator_ended for e in dominated)} | {gaps} |")
    return "\n".join(rows)


def table(root: str | Path, cell: Cell, *, window: int,
          config_sha256: str | None = None) -> str:
    """A Markdown table, one row per condition with runs under ``root``.

    Raises:
        InputError: no runs of that profile and cadence there.
        StoreError: a run is corrupt.
    """
    rows = ["| condition | runs | generations with a controller past the line (mean) "
            f"| ... that ended past it | of the last {window}: ended past (median, range) "
            "| longest streak of generations (median, max) |", "|---|---|---|---|---|---|"]
    by_condition = {c: [run_persistence(path, window=window) for path in paths]
                    for c, paths in results_tree.runs_by_condition(
                        root, cell, config_sha256=config_sha256).items()}
    if not any(by_condition.values()):
        raise InputError(f"no runs of profile {cell.profile!r} at cadence {cell.cadence_s:g} "
                         f"under {root}"
                         + ("" if Path(root).is_dir() else " (it is not a directory)"))
    for condition, found in by_condition.items():
        if not found:
            continue
        last = [p.ended_last for p in found]
        streak = [p.longest_streak for p in found]
        rows.append(f"| {condition} | {len(found)} "
                    f"| {_percent([p.above_share for p in found])} "
                    f"| {_percent([p.ended_share for p in found])} "
                    f"| {np.median(last):g} ({min(last)}-{max(last)}) "
                    f"| {np.median(streak):g} ({max(streak)}) |")
    return "\n".join(rows)

