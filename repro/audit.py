"""An audit of saved results: a seeded sample made again with today's code, each compared.

:func:`candidates` lists the results under a tree (some profiles', or only those made before a
declared results-changing commit, :mod:`repro.changes`); :func:`sample` draws N of them,
seeded; :func:`remake` makes each one's run again under a runs root through the batch runner
(:func:`repro.jobs.run_tasks`: a run complete there is read, not made again, so a stopped audit
resumes and a second one costs no run) and compares its summary with the saved one as
``repro replay`` does (:func:`repro.results_tree.compared`); :func:`write_report` writes what each
gave, ``audit.md`` and ``audit.csv``; :func:`record` writes it into the results' manifests
(:mod:`repro.manifest`).
"""

from __future__ import annotations

import csv
import functools
import io
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from repro import changes, layout, manifest, provenance, results_tree, store
from repro.config import Config
from repro.errors import StoreError
from repro.experiment import Run
from repro.files import write_atomic
from repro.jobs import RunOutput, run_tasks, simulate_task
from repro.names import MANIFEST

REPORT_FILES = ("audit.md", "audit.csv")
IDENTICAL, DIFFERS = "identical", "differs"


@dataclass(frozen=True)
class Verdict:
    """What making one saved result's run again gave.

    Attributes:
        result: the result file.
        run: the run it is the summary of.
        git_commit: the commit that made it (its provenance).
        predates: the declared changes that commit does not hold (short hashes; None: unknown).
        difference: how the summary made again differs (:func:`repro.results_tree.compared`),
            None if identical.
        columns: each summary column that differs, with its value saved and made again.
        remade_at: the commit that made the run again (its provenance under the runs root).
    """

    result: Path
    run: Run
    git_commit: str
    predates: tuple[str, ...] | None
    difference: str | None
    columns: tuple[tuple[str, object, object], ...] = ()
    remade_at: str = ""

    @property
    def outcome(self) -> str:
        """``identical`` or ``differs``."""
        return IDENTICAL if self.difference is None else DIFFERS

    def by_how_much(self) -> str:
        """Each column that differs with both values: ``generations 239 -> 258; ...``."""
        return "; ".join(f"{name} {_shown(saved)} -> {_shown(made)}"
                         for name, saved, made in self.columns)


def _shown(value: object) -> str:
    """A summary value, a float to 6 significant digits."""
    return f"{value:.6g}" if isinstance(value, float) else str(value)


def predates(file: Path, made: dict[str, str]) -> tuple[str, ...] | None:
    """The declared changes a result's commit does not hold (short hashes), None if unknown.

    Its manifest says, if it lists the result at that commit; else the history or release.
    """
    root, place = manifest.place_in(file)
    listed = manifest.read(root).get(place)
    commit = made.get("git_commit", "")
    if listed is not None and listed.git_commit == commit:
        return listed.predates
    lacking = changes.lacked(commit, made.get("versions", ""))
    return None if lacking is None else tuple(c.short for c in lacking)


def profile_dir(top: Path, file: Path) -> str:
    """A result's profile directory under ``top``: ``paper``, or ``libm/paper``.

    A results root inside ``top`` names its own (``results/libm`` holds the paper profile in
    libm arithmetic).
    """
    return file.parents[2].relative_to(top).as_posix()


def candidates(top: Path, *, profiles: Sequence[str] | None = None,
               predating: bool = False) -> list[Path]:
    """The results under ``top`` an audit draws from, in path order.

    Args:
        top: a results root, or a tree of them.
        profiles: only these profile directories' (:func:`profile_dir`; all by default).
        predating: only those made before a declared change (or not known to be after).
    """
    files = layout.every_result_file(top)
    if profiles is not None:
        files = [f for f in files if profile_dir(top, f) in profiles]
    if predating:
        files = [f for f in files if predates(f, results_tree.read_result(f)[1]) != ()]
    return files


def sample(files: Sequence[Path], *, size: int, seed: int) -> list[Path]:
    """``size`` of ``files`` drawn without replacement by ``seed`` (all if fewer), sorted."""
    rng = np.random.default_rng(seed)
    drawn = rng.choice(len(files), size=min(size, len(files)), replace=False)
    return sorted(files[int(i)] for i in drawn)


def _simulate(config: Config, task: Run, _shared: int, *, jobs: int) -> RunOutput:
    """A task's run with its evaluations over ``jobs`` processes (``--jobs``), not the share."""
    return simulate_task(config, task, jobs)


def _not_older(place: Path) -> None:
    """Refuse a complete run at ``place`` made before a declared change: it is no remake.

    The batch runner would take it as done.
    """
    try:
        made = store.read_provenance(place) if store.is_complete(place) else None
    except StoreError:  # corrupt: the batch runner makes it again
        made = None
    if made is None:
        return
    lacking = changes.lacked(made.get("git_commit", ""), made.get("versions", ""))
    if lacking:
        raise StoreError(f"{place} holds a run made at commit {made['git_commit'][:10]}, before "
                         f"the results-changing commit {lacking[-1].short}: it is not the run "
                         f"made again by today's code; move it away, or give another --root")


def runs_root(root: Path, top: Path, file: Path) -> Path:
    """Where a result's run is made again: ``root``, or the same place under it for a root inside.

    The results of ``results/libm`` in ``results`` are made again under ``ROOT/libm``: their
    runs have the paper profile's places, with another config.
    """
    return root / layout.results_root(file).relative_to(top)


def remake(files: Sequence[Path], *, top: Path, root: Path, workers: int,
           jobs: int | None = None,
           on_verdict: Callable[[Verdict], None] | None = None) -> list[Verdict]:
    """Make each result's run again under ``root`` and compare its summary with the saved one.

    Every result is read and checked before the first run. The runs of one configuration
    are made as one batch (:func:`repro.jobs.run_tasks`), over ``workers`` processes; a run
    complete under ``root`` is not made again.

    Args:
        files: the results.
        top: the tree they were drawn from (:func:`candidates`).
        root: the runs root the runs are made under (and kept; :func:`runs_root`).
        workers: local worker processes, a run each.
        jobs: processes each run's evaluations are spread over (None: the workers a batch
            leaves idle); the bytes are the same with any.
        on_verdict: called with each verdict as it is known.

    Returns:
        The verdicts, in the order of ``files``.

    Raises:
        StoreError: a result is unreadable, foreign or a live run's (its people's answers
            are not in a result), or ``root`` holds its run made before a declared change.
        JobError: a run failed, or one of another configuration is in the way under
            ``root`` (the complete ones are kept).
    """
    saved, batches = {}, {}
    for file in files:
        row, made = results_tree.read_result(file)
        config, run = provenance.checked(made, row, file)
        if "users" in made:
            raise StoreError(f"{file} is a live run's summary: its people's answers are kept "
                             f"only in its run directory")
        where = runs_root(root, top, file)
        _not_older(run.place(where))
        saved[file] = (row, made, run, where)
        batches.setdefault((config.sha256(), where), (config, []))[1].append(file)
    compute = (simulate_task if jobs is None
               else functools.partial(_simulate, jobs=jobs))
    verdicts: dict[Path, Verdict] = {}

    def judged(file: Path) -> None:
        row, made, run, where = saved[file]
        verdicts[file] = _verdict(file, row, made, run.place(where))
        if on_verdict is not None:
            on_verdict(verdicts[file])

    for (_, where), (config, group) in batches.items():
        of_run = {saved[file][2]: file for file in group}
        run_tasks(list(of_run), root=where, config=config, workers=workers, compute=compute,
                  on_done=lambda task, of_run=of_run: judged(of_run[task]))
        for file in group:  # those complete under root before: not made, judged now
            if file not in verdicts:
                judged(file)
    return [verdicts[file] for file in files]


def _verdict(file: Path, row: dict, made: dict[str, str], place: Path) -> Verdict:
    """What a result's run made again at ``place`` gave, against its saved ``row``."""
    again = store.read_run(place)["summary"]
    line = results_tree.compared(row, again)
    now = again.to_pylist()[0]
    return Verdict(file, Run.at(place), made.get("git_commit", ""),
                   predates(file, made), line,
                   tuple((name, row[name], now[name])
                         for name in results_tree.columns_differing(row, again)),
                   store.read_provenance(place).get("git_commit", ""))


def _counts(verdicts: Sequence[Verdict], top: Path) -> dict[str, list[int]]:
    """By profile directory: [remade, identical, predating a declared change]."""
    counts: dict[str, list[int]] = {}
    for v in verdicts:
        each = counts.setdefault(profile_dir(top, v.result), [0, 0, 0])
        each[0] += 1
        each[1] += v.difference is None
        each[2] += bool(v.predates)
    return dict(sorted(counts.items()))


def report(verdicts: Sequence[Verdict], *, top: Path, heading: str) -> tuple[str, str]:
    """The audit's Markdown and CSV: a row per profile directory under ``top``, then each result."""
    md = [f"# {heading}", "",
          "| profile | remade | identical | differ | of them made before a results-changing "
          "commit |", "|---|---|---|---|---|"]
    for profile, (remade, same, old) in _counts(verdicts, top).items():
        md.append(f"| {profile} | {remade} | {same} | {remade - same} | {old} |")
    md += ["", "| result | made at | predates | remade at | outcome | what differs |",
           "|---|---|---|---|---|---|"]
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(["result", "profile", "cadence_s", "condition", "index", "git_commit",
                     "predates", "remade_at", "outcome", "columns", "difference"])
    for v in sorted(verdicts, key=lambda v: (profile_dir(top, v.result), v.run.cadence_s,
                                             *v.run.order)):
        old = "?" if v.predates is None else " ".join(v.predates)
        md.append(f"| `{v.result}` | {v.git_commit[:10]} | {old or '-'} | "
                  f"{v.remade_at[:10]} | {v.outcome} | {v.difference or '-'} |")
        writer.writerow([v.result, profile_dir(top, v.result), v.run.cadence_s, v.run.condition,
                         v.run.index, v.git_commit, old, v.remade_at, v.outcome,
                         v.by_how_much(), v.difference or ""])
    return "\n".join(md) + "\n", out.getvalue()


def write_report(verdicts: Sequence[Verdict], out: Path, *, top: Path,
                 heading: str) -> list[Path]:
    """Write ``audit.md`` and ``audit.csv`` into ``out`` (made if need be)."""
    out.mkdir(parents=True, exist_ok=True)
    paths = [out / name for name in REPORT_FILES]
    for path, text in zip(paths, report(verdicts, top=top, heading=heading), strict=True):
        write_atomic(path, text)
    return paths


def record(verdicts: Sequence[Verdict]) -> list[Path]:
    """Write each verdict into its results root's manifest; returns the manifests written.

    A result whose declared changes are unknown (no manifest row, no history) is left out.
    """
    by_root: dict[Path, dict[str, manifest.Entry]] = {}
    for v in verdicts:
        if v.predates is None:
            continue
        root, place = manifest.place_in(v.result)
        outcome = v.outcome if v.difference is None else f"{DIFFERS}: {v.by_how_much()}"
        by_root.setdefault(root, {})[place] = manifest.Entry(
            place, v.git_commit, v.predates, outcome, v.remade_at)
    return [manifest.record(root, found) for root, found in by_root.items()]


def so_far(top: Path) -> str:
    """The audit so far, as the manifests under ``top`` record it: a Markdown table.

    A row per profile directory (:func:`profile_dir`) that holds a result made before a
    results-changing commit, or one remade: its results, how many predate a change, how many
    were remade (``repro audit --record``) and gave the same summary, and the columns of
    those that did not (with how many differ in each).
    """
    rows: dict[str, list] = {}
    for file in sorted(Path(top).rglob(MANIFEST)):
        for entry in manifest.read(file.parent).values():
            where = profile_dir(top, file.parent / entry.result)
            row = rows.setdefault(where, [0, 0, 0, 0, {}])
            row[0] += 1
            row[1] += bool(entry.predates)
            row[2] += bool(entry.audit)
            row[3] += entry.audit == IDENTICAL
            if entry.audit.startswith(f"{DIFFERS}: "):
                for part in entry.audit.removeprefix(f"{DIFFERS}: ").split("; "):
                    name = part.split(" ", 1)[0]
                    row[4][name] = row[4].get(name, 0) + 1
    lines = ["| profile | results | made before a results-changing commit | remade | identical "
             "| differ | columns that differ (results) |", "|---|---|---|---|---|---|---|"]
    for where, (total, old, remade, same, columns) in sorted(rows.items()):
        if old or remade:
            shown = ", ".join(f"{name} ({n})" for name, n in sorted(columns.items())) or "-"
            lines.append(f"| {where} | {total} | {old} | {remade} | {same} | {remade - same} | "
                         f"{shown} |")
    return "\n".join(lines) + "\n"
