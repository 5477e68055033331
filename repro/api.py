"""The Python API: runs, replays, Table 1, sweeps and saved results as pandas DataFrames.

``import repro`` gives these names (``repro.run``, ...); each is a thin function over the code
the command line calls, and takes what its command takes, as keywords:

- :func:`run`: one (profile, condition, seed), in memory or saved under a root, as a
  :class:`RunResult` (its logs as DataFrames, its summary as a dict); :func:`read_run`, a
  saved run directory as the same.
- :func:`replay`: a saved run made again from its recorded config and seed, compared.
- :func:`table1`: the paper's Table 1 from saved runs, as ``table1.csv`` holds it.
- :func:`sweep`: one axis of a study (the cadence, the crowd, the teacher, the timing), as
  ``sweep.csv`` holds it, its trends beside it.
- :func:`load_results`: every saved run as one tidy frame (:mod:`repro.catalog`).

Bad input raises :class:`repro.errors.ReproError` (a ``ValueError`` for a bad config key or
value) with the one line the command line would print. Nothing here changes what a run
computes: ``run(...)`` makes the bytes ``repro run`` makes.
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from repro.catalog import load_results
from repro.config import Config, OwnName, load_profile
from repro.errors import ReproError, StoreError

if TYPE_CHECKING:
    import pandas as pd
    import pyarrow as pa

    from repro.experiment import Run

__all__ = ["RunResult", "Replay", "configure", "load_results", "read_run", "replay", "run",
           "sweep", "table1"]


@dataclasses.dataclass(frozen=True, eq=False)
class RunResult:
    """One run: what made it and what it logged.

    Attributes:
        config: the configuration it ran with (at its cadence).
        condition: single, allied or opposing.
        seed: the run index (``seed=NNNN`` of its place; its random streams come from it).
        generations: a row per generation (docs/api.md lists the columns).
        preferences: a row per answer a user gave.
        models: a row per training of a user model.
        summary: the run's one-row summary as a dict (:data:`repro.summary.SCHEMA`).
        provenance: what made it: config JSON and sha256, seed words, versions, commit.
        path: its run directory, if it is saved (None: in memory only).
        endings: a row per controller that ended past the line and left (only with
            ``run.log_endings``; else None).
    """

    config: Config
    condition: str
    seed: int
    generations: pd.DataFrame
    preferences: pd.DataFrame
    models: pd.DataFrame
    summary: dict
    provenance: dict[str, str]
    path: Path | None = None
    endings: pd.DataFrame | None = None


@dataclasses.dataclass(frozen=True, eq=False)
class Replay:
    """A saved run made again and compared with what is stored.

    Attributes:
        identical: every table the same (a saved result: its summary the same).
        differences: by table, a line on how it differs (empty when identical).
        run: the run made again (in memory; not written).
    """

    identical: bool
    differences: dict[str, str]
    run: RunResult


def configure(profile: str | Path | Config = "paper", *, set: Mapping[str, Any] | None = None,
              cadence: float | None = None, duration: float | None = None,
              writes: bool = False) -> Config:
    """A profile with overrides, as ``--profile``, ``--set``, ``--cadence`` and ``--duration``.

    Args:
        profile: a built-in profile's name, a ``.toml`` file, or a config.
        set: dotted keys and values, e.g. ``{"clients.cadence_s": 20.0, "name": "fast"}``.
        cadence: ``clients.cadence_s``.
        duration: ``run.duration_s``.
        writes: the runs will be saved: a changed profile then needs a name of its own, not
            its profile's or another built-in one's (its runs would pass for theirs).

    Raises:
        ReproError: an unknown profile or key, a value out of range, a key set twice, or (with
            ``writes``) a changed profile under a name that is not its own.
    """
    base = profile if isinstance(profile, Config) else load_profile(profile)
    changes = dict(set or {})
    config = base.replace(**changes) if changes else base
    if writes:
        OwnName().check(profile, base, config)
    named = {}
    for key, value in (("clients.cadence_s", cadence), ("run.duration_s", duration)):
        if value is not None:
            if key in changes:
                raise ReproError(f"{key} is set twice (by set and by its keyword): give one")
            named[key] = value
    return config.replace(**named) if named else config


def _frames(tables: Mapping[str, pa.Table]) -> dict[str, pd.DataFrame]:
    """Each table as a DataFrame (pandas imported first, as pyarrow needs it)."""
    import pandas  # noqa: F401

    return {name: table.to_pandas() for name, table in tables.items()}


def _result(config: Config, run: Run, tables: Mapping[str, pa.Table],
            provenance: Mapping[str, str], path: Path | None) -> RunResult:
    frames = _frames({k: v for k, v in tables.items() if k != "summary"})
    return RunResult(config=run.config(config), condition=run.condition, seed=run.index,
                     generations=frames["generations"], preferences=frames["preferences"],
                     models=frames["models"], summary=tables["summary"].to_pylist()[0],
                     provenance=dict(provenance), path=path, endings=frames.get("endings"))


def run(*, profile: str | Path | Config = "paper", condition: str, seed: int,
        set: Mapping[str, Any] | None = None, cadence: float | None = None,
        duration: float | None = None, root: str | Path | None = None, jobs: int = 1,
        force: bool = False, progress: bool = False) -> RunResult:
    """Make one run, as ``repro run``: the same bytes for the same (config, seed).

    Args:
        profile: a built-in profile's name, a ``.toml`` file, or a config.
        condition: single, allied or opposing.
        seed: the run index, 0 .. 999999.
        set: config overrides by dotted key (:func:`configure`).
        cadence: the clients' cadence in seconds (the profile's by default).
        duration: the run's virtual seconds (the profile's by default).
        root: save it under this runs root, in its place
            ``<root>/<profile>/cadence=<s>/<condition>/seed=<NNNN>/`` (None: in memory only).
        jobs: processes evaluating each generation's controllers (the same bytes with any).
        force: replace a run saved at its place.
        progress: show a bar of the run's virtual time (tqdm's, a notebook's widget there).

    Raises:
        ReproError: bad input (as :func:`configure`, an unknown condition, a seed out of
            range), a run already saved there without ``force``, or runs of its profile
            there made by another configuration.
    """
    from repro import store
    from repro.evaluations import Evaluations
    from repro.events import simulate
    from repro.experiment import Cell, Run

    config = configure(profile, set=set, cadence=cadence, duration=duration,
                       writes=root is not None)
    one = Run.of(config, condition, seed)
    if root is None:
        with Evaluations(jobs) as evaluations, _bar(one.config(config), progress) as shown:
            tables, provenance, _ = simulate(config, one, evaluations=evaluations,
                                             on_generation=shown)
        return _result(config, one, tables, provenance, None)
    path = one.place(root)
    if store.is_complete(path) and not force:
        raise StoreError(f"{path} exists already (force=True replaces it)")
    found = store.a_configuration(root, Cell.of(config), besides=path)
    if found is not None and found[1] != config.sha256():
        raise StoreError(f"{found[0]} was made by another configuration of profile "
                         f"{config.name}: runs of a changed profile need a name of their own")
    with (store.claim(path, wait=False), Evaluations(jobs) as evaluations,
          _bar(one.config(config), progress) as shown):
        tables, provenance, timing = simulate(config, one, evaluations=evaluations,
                                              on_generation=shown)
        store.write_run(path, tables, provenance=provenance, timing=timing, force=force)
    return _result(config, one, tables, provenance, path)


def _bar(config: Config, shown: bool) -> contextlib.AbstractContextManager:
    """A run's progress by virtual time, if ``shown``: the server's callback (or None)."""
    if not shown:
        return contextlib.nullcontext()
    from repro.progress import run_bar

    return run_bar(config.run.duration_s, widget=True)


def read_run(path: str | Path) -> RunResult:
    """A saved run directory as a :class:`RunResult`, every file checked.

    Raises:
        StoreError: it is not a complete run, or a file is corrupt or foreign.
    """
    from repro import store
    from repro.provenance import recorded

    path = Path(path)
    tables = {**store.read_run(path), **store.read_extras(path)}
    provenance, config, one = recorded(path)
    return _result(config, one, tables, provenance, path)


def replay(path: str | Path, *, jobs: int = 1) -> Replay:
    """Make a saved run again from its recorded config and seed, and compare, as ``repro replay``.

    Args:
        path: a run directory, or a saved result (``results/.../seed=NNNN.parquet``, whose
            summary alone is compared).
        jobs: processes evaluating each generation's controllers.

    Raises:
        StoreError: it is not a run or a result, or is corrupt; a live run (``repro serve``)
            is replayed by ``repro replay``, which feeds its people's answers back.
    """
    from repro import replays
    from repro.evaluations import Evaluations
    from repro.events import simulate

    saved = replays.read(path)
    if "users" in saved.provenance:
        raise StoreError(f"{saved.path} is a live run: replay it with `repro replay "
                         f"{saved.path}`")
    with Evaluations(jobs) as evaluations:
        tables, replayed, _ = simulate(saved.config, saved.run, evaluations=evaluations)
    differ = saved.differences(tables)
    return Replay(identical=not differ, differences=differ,
                  run=_result(saved.config, saved.run, tables, replayed, None))


def _results_place(results: str | Path | None, *, new_results: bool) -> Path | None:
    """``results`` as a path; it must exist unless ``new_results`` (a typo starts no batch)."""
    if results is None:
        return None
    results = Path(results)
    if not results.is_dir() and not new_results:
        raise StoreError(f"the results directory {results} does not exist: give results= an "
                         f"existing one (the clone's results, from its top), or new_results=True "
                         f"to start one")
    return results


def _make(config: Config, planned: list, *, root: Path, results: Path | None, workers: int,
          older_too: bool) -> None:
    """Make and save what ``planned`` lacks (:class:`repro.batch.Batch`)."""
    from repro.batch import Batch
    from repro.pool import cores

    Batch(config, tuple(planned), root, results, older_too=older_too).make(
        workers=workers or cores())


def table1(profile: str | Path | Config = "paper", *, runs: int = 30,
           results: str | Path | None = "results", root: str | Path = "runs",
           conditions: Sequence[str] | None = None, cadence: float | None = None,
           set: Mapping[str, Any] | None = None, make: bool = False, workers: int = 0,
           new_results: bool = False) -> pd.DataFrame:
    """Table 1 of a profile, as ``repro table1`` computes it: the rows of its ``table1.csv``.

    Args:
        profile: a built-in profile's name, a ``.toml`` file, or a config.
        runs: runs per condition, indices ``0 .. runs - 1``.
        results: the saved summaries (``results``); None: the runs under ``root`` only.
        root: the runs root, read too (and where ``make`` makes runs).
        conditions: the conditions shown (all three by default).
        cadence: the clients' cadence (the profile's by default).
        set: config overrides by dotted key (:func:`configure`).
        make: first make and save the runs ``results`` lacks (that may be hours: the CLI's
            ``--dry-run`` says how long); else only what is saved is shown.
        workers: local processes for ``make`` (0: one per core).
        new_results: ``results`` may be made if it does not exist.

    Returns:
        A frame with columns ``quantity``, ``condition``, ``paper`` (as the paper prints it,
        text), ``paper_computed`` and ``ours`` (numbers; NaN where empty): one row per
        quantity and condition (docs/api.md lists the quantities).

    Raises:
        ReproError: bad input, no runs, or a run corrupt or of another configuration.
    """
    from repro import jobs
    from repro.experiment import CONDITIONS, Cell
    from repro.stats.table1 import table1_csv

    config = configure(profile, set=set, cadence=cadence, writes=make)
    shown = list(CONDITIONS if conditions is None else conditions)
    place = _results_place(results, new_results=new_results)
    if make:
        _make(config, jobs.plan(root=root, config=config, conditions=shown, runs=runs),
              root=Path(root), results=place, workers=workers, older_too=False)
    text = table1_csv(root, Cell.of(config), results=place, runs=runs, conditions=shown)
    return _csv_frame(text, text_columns=("quantity", "condition", "paper"))


def sweep(axis: str, values: Sequence[float], *, profile: str | Path | Config = "paper",
          runs: int = 10, conditions: Sequence[str] | None = None,
          results: str | Path | None = "results", root: str | Path = "runs",
          set: Mapping[str, Any] | None = None, make: bool = False, workers: int = 0,
          new_results: bool = False) -> pd.DataFrame:
    """A study along one axis, as ``repro sweep`` computes it: the rows of its ``sweep.csv``.

    Args:
        axis: cadence, users, opposing_users, epsilon, beta, threshold, cv or leave
            (:data:`repro.axes.AXES`).
        values: the points, e.g. ``[15, 30, 60]`` (cadence) or ``[0, 0.1, 0.2]`` (epsilon).
        profile: the base profile: a built-in name, a ``.toml`` file, or a config.
        runs: runs per point and condition.
        conditions: the conditions shown (the axis' conditions by default).
        results: the saved summaries; None: the runs under ``root`` only.
        root: the runs root, read too (and where ``make`` makes runs).
        set: overrides of the base profile (:func:`configure`).
        make: first make and save the runs ``results`` lacks; else only what is saved.
        workers: local processes for ``make`` (0: one per core).
        new_results: ``results`` may be made if it does not exist.

    Returns:
        A frame with the axis' column (``cadence_s`` for the cadence, else the axis' name),
        ``condition``, ``measure``, ``n``, ``runs``, ``mean``, ``low``, ``high``: one row per
        point, condition and measure (each mean over the runs of the point, with its 95%
        interval). Its ``attrs["trend"]`` holds ``trend.csv``: each measure's slope along the
        axis per condition.

    Raises:
        ReproError: bad input (an unknown axis, a value the axis does not take, a condition
            it does not change), a point without runs, or a run corrupt or foreign.
    """
    from repro import jobs
    from repro.axes import AXES
    from repro.stats.sweep import sweep_csv

    if axis not in AXES:
        raise ReproError(f"unknown axis {axis!r} (known: {', '.join(AXES)})")
    line = AXES[axis]
    config = configure(profile, set=set, writes=make)
    shown = list(line.conditions if conditions is None else conditions)
    if odd := [c for c in shown if c not in line.conditions]:
        raise ReproError(f"the {axis} axis changes only the {' and '.join(line.conditions)} "
                         f"condition(s), not {', '.join(odd)}")
    points = {float(v): line.point(config, float(v)) for v in values}
    place = _results_place(results, new_results=new_results)
    if make:
        for point, planned in jobs.plan_axis(root=root, axis=line, config=config, points=points,
                                             conditions=shown, runs=runs):
            _make(point, planned, root=Path(root), results=place, workers=workers,
                  older_too=True)
    estimates, trends = sweep_csv(root, profile=config.name, values=list(points), axis=axis,
                                  config=config, results=place, runs=runs, conditions=shown)
    frame = _csv_frame(estimates, text_columns=("condition", "measure"))
    frame.attrs["trend"] = _csv_frame(trends, text_columns=("measure", "condition"))
    return frame


def _csv_frame(text: str, *, text_columns: Sequence[str]) -> pd.DataFrame:
    """A CSV this package wrote: ``text_columns`` as text ("" if empty), the rest numbers."""
    import pandas as pd

    header = pd.read_csv(io.StringIO(text), nrows=0).columns
    return pd.read_csv(io.StringIO(text), dtype={c: str for c in text_columns},
                       keep_default_na=False,
                       na_values={c: [""] for c in header if c not in text_columns})
