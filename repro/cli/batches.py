"""Many runs: ``table1``, ``sweep`` and ``calibrate``, on a local pool or a Dask cluster.

A batch checks every place it writes before its first run, saves each complete run's summary
under ``--results`` as it finishes (even after a failure or a stop), and writes its table
beside the results only when the table shows every run saved there, saying where it wrote.
It cannot start by accident: a ``--results`` that does not exist is refused (a typo) unless
``--new-results`` is given; ``--dry-run`` says what it would make, where, and the CPU time it
would take, making and writing nothing; and one of more than :data:`CONFIRM_CPU_S` of CPU time
starts only when confirmed (``--yes``, or asked on a terminal).
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from repro import layout
from repro.axes import AXES, Axis, AxisError
from repro.cli.options import (
    UsageError,
    add_command,
    common_options,
    condition_list,
    config_of,
    count,
    dask_address,
    nonempty_path,
    processes,
    refuse_borrowed_name,
    run_count,
    value_list,
    whole,
    workers_of,
)
from repro.cli.places import no_empty_leftovers, replaceable, writable, writing
from repro.config import Config
from repro.experiment import CONDITIONS, MAX_RUNS, Cell, Run
from repro.names import SWEEP_CSV, SWEEP_FILES, TABLE1_FILES

RESUMABLE = "complete runs are kept, rerun to resume"  # what a stopped batch leaves
MAX_CALIBRATION = 1_000  # runs per condition: seeds 9000..9999 (calibrate.FIRST_INDEX on)
CONFIRM_CPU_S = 3600.0  # a batch of more CPU time starts only when confirmed (--yes, or asked)


def cmd_table1(args: argparse.Namespace) -> int:
    """Run every missing (condition, seed) of Table 1, then compute and write the table."""
    from repro import jobs
    from repro.stats import write_table1

    config = config_of(args)
    _batch_places(args)
    for place in {args.out, *(Cell.of(config).place(r)
                              for r in (args.results, args.root) if r is not None)} - {None}:
        replaceable(place, TABLE1_FILES, "Table 1")
    left = _plan_batch(args, config, jobs.plan(root=args.root, config=config,
                                               conditions=args.conditions, runs=args.runs))
    _make_planned(args)
    out_dir, note = _table_dir(args, config)
    place = out_dir or Cell.of(config).place(args.results or args.root)
    if args.dry_run:
        return _say_plan(args, place, TABLE1_FILES)
    with writing(out_dir or "Table 1's files"):
        text = write_table1(args.root, Cell.of(config),
                            success_rule=config.run.success_rule, results=args.results,
                            runs=args.runs, conditions=args.conditions, out_dir=out_dir)
    _say(note)
    print(text)
    _say_wrote(place, TABLE1_FILES)
    _say_left(left)
    return 0


def _batch_places(args: argparse.Namespace, *, conditions: tuple[str, ...] = CONDITIONS) -> None:
    """Refuse, before any run, options at odds or a place that cannot be written.

    It also fills in ``--runs`` and ``--conditions`` (``conditions``) where not given, noting
    in ``args.named_size`` whether either was (see :func:`_plan_batch`).
    """
    args.named_size = args.runs is not None or args.conditions is not None
    args.runs = args.default_runs if args.runs is None else args.runs
    args.conditions = list(conditions) if args.conditions is None else args.conditions
    args.planned = []  # each batch planned, made once all are (see _plan_batch)
    if args.saved_only and (args.workers is not None or args.dask is not None):
        raise UsageError("--saved-only makes no run: --workers and --dask have none to make")
    if args.saved_only and args.dry_run:
        raise UsageError("--saved-only makes no run: --dry-run has none to show")
    if args.new_results and args.results is None:
        raise UsageError("--new-results makes the --results directory: give --results DIR")
    if args.results is not None and not os.path.lexists(args.results) and not args.new_results:
        raise UsageError(f"--results {args.results} does not exist: name an existing results "
                         f"directory (e.g. results), or add --new-results to start one there")
    for option in ("root", "results", "out"):
        if getattr(args, option) is not None:
            writable(getattr(args, option), f"--{option}")


def _plan_batch(args: argparse.Namespace, config: Config, planned: list[Run], *,
                older_too: bool = False) -> tuple[int, int] | None:
    """Plan what ``planned`` lacks (:class:`repro.batch.Batch`), to save under ``--results``.

    Every place it will save in is checked first; the batch is kept in ``args.planned`` for
    :func:`_make_planned`, so that every batch of a command is checked (and its size known)
    before any run starts. With ``--saved-only`` it plans nothing and returns (runs still to
    make, runs planned), for :func:`_say_left` once the table is written.
    """
    from repro.batch import Batch

    if args.results is not None:  # each condition's place, e.g. not under a file
        one_each = {(t.cell, t.condition): t for t in planned}
        for task in one_each.values():
            writable(task.result_file(args.results).parent, "--results")
    batch = Batch(config, tuple(planned), args.root, args.results, force=args.force,
                  older_too=older_too)
    if args.saved_only:
        return batch.left(), len(planned)
    if batch.todo:
        refuse_borrowed_name(args)
    if len(planned) > len(batch.todo):
        if batch.todo and not args.named_size:  # a committed study: hours of runs, never by default
            raise UsageError(f"{len(batch.todo)} of the {len(planned)} runs are not saved in "
                             f"{args.results}: to make them, name --runs or --conditions (or "
                             f"show what is saved with --saved-only)")
        print(f"{len(planned) - len(batch.todo)} of {len(planned)} runs are saved in "
              f"{args.results}", file=sys.stderr)
    args.planned.append(batch)
    return None


def _make_planned(args: argparse.Namespace) -> None:
    """Make every batch :func:`_plan_batch` planned, in order, once a large one is confirmed.

    Nothing with ``--dry-run`` or ``--saved-only``.
    """
    if args.dry_run or args.saved_only:
        return
    _confirmed(args)
    for batch in args.planned:
        with no_empty_leftovers(args.root / batch.config.name):
            batch.make(workers=workers_of(args), dask_address=args.dask)


def _estimated(args: argparse.Namespace) -> tuple[int, float, list[str]]:
    """The planned batches' runs to make, their CPU seconds, and where the figures come from."""
    from repro import jobs

    made, cpu_s, sources = 0, 0.0, []
    for batch in args.planned:
        count, seconds, source = jobs.estimate(batch.todo, root=args.root, config=batch.config,
                                               force=args.force, measured=batch.planned)
        made, cpu_s = made + count, cpu_s + seconds
        sources += [source] if count and source not in sources else []
    return made, cpu_s, sources


def _on_a_terminal() -> bool:
    """Whether someone is there to ask: stdin and stderr are a terminal."""
    return sys.stdin.isatty() and sys.stderr.isatty()


def _confirmed(args: argparse.Namespace) -> None:
    """Refuse a batch of more than :data:`CONFIRM_CPU_S` of CPU time unless it is confirmed.

    ``--yes`` confirms it; on a terminal the user is asked; in a script it is refused.
    """
    from repro.progress import interval

    made, cpu_s, _ = _estimated(args)
    if args.yes or cpu_s <= CONFIRM_CPU_S:
        return
    size = f"{made} runs to make, ~{interval(cpu_s)} of CPU time"
    if not _on_a_terminal():
        raise UsageError(f"{size}: over the {interval(CONFIRM_CPU_S)} a batch starts without "
                         f"asking; add --yes to start it (--dry-run says what it would make)")
    print(f"{size} (--dry-run says more): start it? [y/N] ", end="", file=sys.stderr,
          flush=True)
    if sys.stdin.readline().strip().lower() not in ("y", "yes"):
        raise UsageError(f"not started: {size}, not confirmed")


def _say_left(left: tuple[int, int] | None) -> None:
    """After a ``--saved-only`` table: how many of its runs are still to make."""
    if left is not None:
        print(f"--saved-only: {left[0]} of {left[1]} runs are still to make; made none, showed "
              f"what is saved", file=sys.stderr)


def _say_plan(args: argparse.Namespace, place: Path, files: tuple[str, ...]) -> int:
    """``--dry-run``: what the batch would make, where, and how long it would take; exit 0."""
    from repro import jobs
    from repro.pool import cores

    planned = sum(len(p.planned) for p in args.planned)
    lacking = sum(len(p.todo) for p in args.planned)
    made, cpu_s, sources = _estimated(args)
    saved = "" if args.results is None else f"; {planned - lacking} saved in {args.results}"
    lines = [f"dry run, nothing made: {planned} runs planned ({', '.join(args.conditions)}, "
             f"{args.runs} a condition{_points_text(args)}){saved}"]
    if made:
        slots = workers_of(args) if args.dask is None else None
        places = sorted({str(t.cell.place(args.root)) for p in args.planned
                         for t in p.todo})
        lines += [f"would make {made} runs under {', '.join(places)}"
                  + (f", saving their summaries in {args.results}" if args.results else ""),
                  jobs.estimate_line(made, cpu_s, "; ".join(sources), slots=slots or cores())
                  + ("" if slots else " (slots here: a Dask cluster has its own)")]
    else:
        lines.append("would make no run: every one is saved or complete")
    lines.append(f"would write {', '.join(files)} in {place}")
    print("\n".join(lines))
    return 0


def _points_text(args: argparse.Namespace) -> str:
    """A sweep's points for the dry run's first line ("" for Table 1)."""
    values = getattr(args, "values", None)
    if values is None:
        return ""
    axis = AXES[args.parameter]
    return f", at {len(values)} points: {', '.join(axis.at(v) for v in values)}"


def _say_wrote(place: Path, files: tuple[str, ...]) -> None:
    """Where a table or sweep was written, on stderr."""
    print(f"wrote {', '.join(files)} in {place}", file=sys.stderr)


def _table_dir(args: argparse.Namespace, config: Config) -> tuple[Path | None, str | None]:
    """Where Table 1 goes: ``--out``; else beside the results only if it shows all of them.

    A committed table stands for every summary saved under ``--results``; a table of fewer
    runs or conditions goes under ``--root`` instead, with the note that says so (for stderr
    once the table is written: an error is then its one line).
    """
    if args.out is not None or args.results is None:
        return args.out, None
    saved = layout.result_files(args.results, Cell.of(config))
    named = [Run.saved_at(f) for f in saved]  # the table reads each whole
    if all(run.index < args.runs and run.condition in args.conditions for run in named):
        return None, None
    out = Cell.of(config).place(args.root)
    return out, _elsewhere(Cell.of(config).place(args.results), "table", out)


def _sweep_dir(args: argparse.Namespace, config: Config) -> tuple[Path | None, str | None]:
    """Where the sweep goes: ``--out``; else its place under ``--results``, unless it drops runs.

    Its place is ``<results>/<profile>`` for the cadence, ``.../sweep-<axis>`` for another axis.
    A sweep saved there is replaced only by one that shows each of its points and conditions
    with as many runs a point; a sweep of fewer goes under ``--root``, with the note that says
    so (as :func:`_table_dir`'s).
    """
    import csv

    if args.out is not None or args.results is None:
        return args.out, None
    axis = AXES[args.parameter]
    place = axis.sweep_dir(args.results, config.name)
    try:
        with open(place / SWEEP_CSV, newline="") as file:
            rows = list(csv.DictReader(file))
        shown = {(float(row[axis.column]), row["condition"]) for row in rows}
        most = max((int(row["runs"]) for row in rows), default=0)
    except (OSError, KeyError, ValueError):
        return place, None  # none there yet (or not one of ours: it is replaced)
    asked = {(c, condition) for c in args.values for condition in args.conditions}
    if shown <= asked and most <= args.runs:
        return place, None
    out = axis.sweep_dir(args.root, config.name)
    return out, _elsewhere(place, "sweep", out)


def _elsewhere(place: Path, what: str, out: Path) -> str:
    """The note that this table or sweep goes to ``out``, as ``place`` holds more."""
    return (f"note: {place} holds runs this {what} leaves out, so its {what} there stays; this "
            f"one goes to {out}")


def _say(note: str | None) -> None:
    """A note on stderr, if there is one."""
    if note is not None:
        print(note, file=sys.stderr)


def cmd_sweep(args: argparse.Namespace) -> int:
    """Table 1's conditions at each point of an axis, then the sweep's table and plot."""
    from repro import jobs
    from repro.stats import write_sweep

    config = config_of(args)
    axis = AXES[args.parameter]
    if odd := [c for c in args.conditions or () if c not in axis.conditions]:
        raise UsageError(f"--conditions: the {axis.name} axis changes only the "
                         f"{' and '.join(axis.conditions)} condition"
                         f"{'s' if len(axis.conditions) > 1 else ''}, not {', '.join(odd)}")
    _batch_places(args, conditions=axis.conditions)
    points = _points(axis, config, args.values)
    for place in {args.out, *(axis.sweep_dir(r, config.name) for r in (args.results, args.root)
                              if r is not None)} - {None}:
        replaceable(place, SWEEP_FILES, "the sweep")
    batches = jobs.plan_axis(root=args.root, axis=axis, config=config, points=points,
                             conditions=args.conditions, runs=args.runs)
    if axis.of_runs:  # one profile: one batch over every cadence
        left = _plan_batch(args, *batches[0], older_too=True)
    else:  # a profile per point: a batch each, in the order given
        left = None
        for value, (point, planned) in zip(points, batches, strict=True):
            print(f"{axis.at(value)}: profile {point.name}{_single_note(axis, value)}",
                  file=sys.stderr)
            still = _plan_batch(args, point, planned, older_too=True)
            left = still if left is None else (left[0] + still[0], left[1] + still[1])
    _make_planned(args)
    if args.saved_only:
        args.values = _values_with_runs(args, axis, points)
    out_dir, note = _sweep_dir(args, config)
    place = out_dir or axis.sweep_dir(args.root, config.name)
    if args.dry_run:
        return _say_plan(args, place, SWEEP_FILES)
    with writing(out_dir or "the sweep's files"):
        text = write_sweep(args.root, profile=config.name, values=args.values, axis=axis.name,
                           config=config, results=args.results, runs=args.runs,
                           conditions=args.conditions, out_dir=out_dir)
    _say(note)
    print(text)
    _say_wrote(place, SWEEP_FILES)
    _say_left(left)
    return 0


def _points(axis: Axis, config: Config, values: list[float]) -> dict[float, Config]:
    """Each point's config, all checked before any run (a bad value: one line)."""
    try:
        return {value: axis.point(config, value) for value in values}
    except AxisError as err:
        raise UsageError(f"--values: {err}") from None


def _single_note(axis: Axis, value: float) -> str:
    """What a point's line adds where its runs are the single condition's ("" elsewhere)."""
    return ", its single runs (a crowd of one)" if axis.is_single(value) else ""


def _values_with_runs(args: argparse.Namespace, axis: Axis,
                      points: dict[float, Config]) -> list[float]:
    """The points of ``--values`` with a run saved or under ``--root``; a line per other."""

    def has_runs(value: float) -> bool:
        cell, read = Cell.of(points[value]), axis.conditions_at(value, args.conditions)
        found = [*layout.run_dirs(args.root, cell), *(
            () if args.results is None else layout.result_files(args.results, cell))]
        return any(place.parent.name in read for place in found)

    kept = [v for v in args.values if has_runs(v)]
    if not kept:  # the error alone, not a note per point before it
        given = ",".join(axis.text(v) for v in args.values)
        raise UsageError(f"--saved-only: no {axis.noun} of --values {given} has a run yet")
    for value in (v for v in args.values if v not in kept):
        print(f"note: no run at {axis.at(value)} yet: left out", file=sys.stderr)
    return kept


def cmd_calibrate(args: argparse.Namespace) -> int:
    """Fit the cost model to the paper's generations per run (single 312, allied 259)."""
    from repro.events import calibrate

    config = config_of(args)
    try:
        fitted = calibrate.calibrate(config, runs=args.runs, workers=workers_of(args),
                                     rounds=args.rounds, jobs=args.jobs)
    except ValueError as err:  # the runs leave nothing to fit, or no positive solution
        raise UsageError(str(err)) from None
    print(fitted)
    return 0


def _batch_options(p: argparse.ArgumentParser, *, runs: int, files: str, saved: str,
                   out: str, conditions: str = "all three") -> None:
    """The options of a batch of runs: how many, where computed and saved, what is shown."""
    p.add_argument("--runs", type=run_count, default=None,
                   help=f"runs per condition ({runs}; at most {MAX_RUNS})")
    p.set_defaults(default_runs=runs)
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", type=processes, default=None,
                       help="local worker processes (one per core); kill -USR1 this "
                            "process to finish the runs in flight and start no other")
    where.add_argument("--dask", type=dask_address, metavar="ADDRESS",
                       help="a Dask scheduler tcp://host:port or scheduler file (start "
                            "its workers with --nthreads 1: one run per process and core)")
    making = p.add_mutually_exclusive_group()
    making.add_argument("--force", action="store_true", help="recompute complete runs")
    making.add_argument("--saved-only", action="store_true",
                        help="make no runs: show the runs saved and complete so far (e.g. "
                             "while the batch that makes them is still going)")
    p.add_argument("--results", type=nonempty_path, metavar="DIR",
                   help=f"committed run summaries, an existing directory: runs saved there "
                        f"are not redone, new runs are saved there, and {saved}")
    p.add_argument("--new-results", action="store_true",
                   help="make --results DIR if it does not exist (without it a --results that "
                        "does not exist is refused: a typo starts no batch)")
    p.add_argument("--yes", action="store_true",
                   help=f"start a batch of more than {CONFIRM_CPU_S / 3600:g} CPU-hour without "
                        f"asking (on a terminal it asks; in a script it is refused without it)")
    p.add_argument("--dry-run", action="store_true",
                   help="make and write nothing: say how many runs it would make, where, their "
                        "CPU time, and where its files would go")
    p.add_argument("--conditions", type=condition_list, default=None,
                   metavar="LIST", help="run and show only these conditions, e.g. single "
                                        f"({conditions})")
    p.add_argument("--out", type=nonempty_path, metavar="DIR",
                   help=f"write {files} here (default: {out})")


def add_commands(sub: argparse._SubParsersAction) -> None:
    """table1, sweep and calibrate: many runs, on a pool or a cluster."""
    p = add_command(sub, "table1", cmd_table1,
                    "run what is missing of Table 1, then write the table",
                    kept=RESUMABLE, writes=True)
    common_options(p)
    _batch_options(p, runs=30, files="table1.md, .csv, .png", saved="the table is written there",
                   out="beside the runs, under --results when the table shows every run "
                       "saved there")

    p = add_command(sub, "sweep", cmd_sweep,
                    "Table 1's conditions along one axis (the cadence, the crowd, the teacher, "
                    "the timing): each measure of a run per point with 95% intervals, its "
                    "trend, one panel each (docs/cadence.md, docs/crowds.md)",
                    kept=RESUMABLE, writes=True)
    p.add_argument("parameter", choices=list(AXES), metavar="AXIS",
                   help="what is swept: " + "; ".join(f"{a.name} ({a.key})"
                                                      for a in AXES.values()))
    p.add_argument("--values", type=value_list, required=True,
                   help="e.g. 15,30,60,120,240 (cadence) or 1,2,4,8 (users; 1: the single "
                        "condition, a crowd of one)")
    common_options(p, cadence=False)
    _batch_options(p, runs=10, files=", ".join(SWEEP_FILES),  # the study's
                   saved="the sweep is written under DIR/<profile>; a result saved before the "
                         "summary's later columns is made again to fill them",
                   out="under --results, else beside the runs",
                   conditions="all three; of " + ", ".join(
                       f"{a.name}: {','.join(a.conditions)}" for a in AXES.values()
                       if a.conditions != CONDITIONS))

    p = add_command(sub, "calibrate", cmd_calibrate,
                    "fit the cost model to the paper's generation counts: real runs (--runs per "
                    "condition, single and allied, each --rounds), then the profile's new [cost] "
                    "table",
                    kept="nothing was fitted")
    common_options(p, root=None)
    p.add_argument("--runs", type=whole(1, MAX_CALIBRATION), default=4,
                   help=f"runs per condition per round (4; at most {MAX_CALIBRATION})")
    p.add_argument("--rounds", type=count, default=2, help="fixed-point rounds (2)")
    p.add_argument("--workers", type=processes, default=None,
                   help="worker processes, one run each (one per core)")
    p.add_argument("--jobs", type=processes, default=None,
                   help="processes evaluating each run's controllers (the workers a round "
                        "leaves idle)")
