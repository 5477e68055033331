"""A results tree: the run summaries ``results/`` commits, each run's summary alone.

A run's own summary (its columns, its check, its measures) is :mod:`repro.summary`.

A complete run's ``summary.parquet`` is copied to its result file
(:meth:`repro.experiment.Run.result_file`) by :func:`save_summary`, each checked on every read
against the place it is in (:func:`read_result`). Tables are built from those files and any run
directories (:func:`load_summaries`; their paths by condition: :func:`runs_by_condition`), each
run checked the same way, so a later batch only adds the runs that are missing; a result made
before a results-changing commit is read only if its root's manifest marks it
(:func:`repro.manifest.check`). :func:`compared` says what differs between a saved summary and
its run made again (``repro replay`` of a result, ``repro audit``).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import pyarrow as pa

from repro import difference, layout, manifest, store, summary
from repro.experiment import CONDITIONS, Cell, Run, RunError, order
from repro.files import write_atomic
from repro.names import table_file
from repro.store import StoreError


def _run_of(row: Mapping[str, object]) -> Run:
    """The run a summary row says it is, or StoreError."""
    try:
        return Run.of_row(row)
    except RunError as err:
        raise StoreError(str(err)) from None


def save_summary(path: str | Path, results: str | Path) -> Path:
    """Copy a complete run's summary into ``results``; a result already there is kept.

    Unless that result is the same run's, saved before the summary's newest columns existed
    (:func:`repro.summary.older`): then the fuller summary replaces it.

    Returns:
        The result file.

    Raises:
        StoreError: the run is not complete, or the result there is another run's.

    """
    path = Path(path)
    row = store.read_run(path)["summary"].to_pylist()[0]
    target = _run_of(row).result_file(results)
    if target.exists():
        saved = read_result(target)[0]
        if any(saved[name] != row[name] for name in summary.VERSIONS.schema(1).names):
            raise StoreError(f"{target} holds another run than {path} (remove it to replace "
                             f"it)")
        if not summary.older(saved) or summary.older(row):
            return target
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        write_atomic(target, table_file(path, "summary").read_bytes())
    except OSError as err:
        raise StoreError(f"{target}: saving the summary failed: "
                         f"{store.one_line(err)}") from None
    return target


def read_result(file: str | Path) -> tuple[dict, dict[str, str]]:
    """Return a result file's summary row and provenance, checked against its name."""
    file = Path(file)
    row, provenance = store.summary_file(file)
    expected = _run_of(row).result_file(layout.results_root(file))
    if expected != file:
        raise StoreError(f"{file} belongs to {expected} (foreign file)")
    return row, provenance


def _as_saved(row: Mapping[str, object], made: pa.Table) -> tuple[pa.Table, pa.Table]:
    """A saved summary row and its run's summary made again, as two tables to compare.

    A row saved before some of the summary's columns existed is compared without them
    (:func:`repro.summary.like`).
    """
    made = summary.like(made, row)
    return pa.Table.from_pylist([dict(row)]), pa.Table.from_pylist(made.to_pylist())


def compared(row: Mapping[str, object], made: pa.Table) -> str | None:
    """One line on how a run's summary made again differs from its saved ``row``, or None."""
    return difference.describe("summary", *_as_saved(row, made))


def columns_differing(row: Mapping[str, object], made: pa.Table) -> list[str]:
    """The summary columns in which a run's summary made again differs from its saved row."""
    saved, again = _as_saved(row, made)
    return [name for name in saved.column_names
            if difference.describe(name, saved.select([name]), again.select([name]))]


def load_summaries(root: str | Path, cell: Cell, *, results: str | Path | None = None,
                   runs: int | None = None, config_sha256: str | None = None) -> list[dict]:
    """Return the summaries of one cell, each run or result file checked whole.

    The one loader of a tree: a run directory's summary and provenance must each name the run
    of its place, a result's summary its place's.

    Args:
        root: the runs root.
        cell: the profile and cadence.
        results: also read the result files under this root. A run saved there is read from
            the runs root only if the saved summary is older (lacks the later columns) and
            the run there is the same run (its config); the user's own runs of another
            configuration under the runs root are not this table's.
        runs: only run indices ``0 .. runs - 1`` (all by default).
        config_sha256: the config of the cell, which every run must have been made with: a
            profile file that takes another's name makes runs that are not its.

    Returns:
        Summary rows by condition order then index.

    Raises:
        StoreError: a run or result is corrupt or foreign, a summary or a provenance does
            not match its place, the runs were made with different configurations (config
            sha256) or not with ``config_sha256``, or a result predates a results-changing
            commit and its manifest does not mark it.

    """
    found: dict[tuple[str, int], dict] = {}
    shas: dict[str, Path] = {}

    def asked_for(path: Path) -> bool:  # one not asked for is not read: a broken one is no bar
        return runs is None or layout.index_of(path) < runs

    sources = [] if results is None else [
        (file, *read_result(file)) for file in layout.result_files(results, cell)
        if asked_for(file)]
    for file, _, made in sources:
        manifest.check(file, made)
    saved = {(row["condition"], row["index"]): (row, made.get("config_sha256"))
             for _, row, made in sources}
    for path in layout.run_dirs(root, cell):
        key = (path.parent.name, layout.index_of(path))
        if not asked_for(path) or (key in saved and not summary.older(saved[key][0])):
            continue
        row, provenance = _checked_run(root, path)
        if key in saved and provenance.get("config_sha256") != saved[key][1]:
            continue  # not the saved run made again: the user's own, of another configuration
        sources.append((path, row, provenance))
    for path, row, provenance in sources:  # a fuller summary of a saved run replaces it
        key = (row["condition"], row["index"])
        if key not in found or summary.older(found[key]):
            found[key] = row
        shas.setdefault(provenance.get("config_sha256", "none"), path)
    store.one_configuration(shas, cell)
    for sha, path in shas.items():
        if config_sha256 is not None and sha != config_sha256:
            raise StoreError(f"{path} was made with another configuration of profile "
                             f"{cell.profile!r} than the one given (config sha256 {sha[:12]}, not "
                             f"{config_sha256[:12]}; another --duration?): its runs are not "
                             f"this profile's")
    return [found[key] for key in sorted(found, key=lambda k: order(*k))]


def _checked_run(root: str | Path, path: Path) -> tuple[dict, dict[str, str]]:
    """A run directory's summary row and provenance, read whole, each naming its place's run.

    Raises:
        StoreError: the place is not a run's, a file is corrupt or foreign, or the provenance
            or the summary is another run's than the place's (copied or moved there).
    """
    run = Run.at(path)
    row = store.read_run(path)["summary"].to_pylist()[0]
    provenance = store.read_provenance(path)
    if not run.named_in(provenance):
        raise StoreError(f"{path} holds {provenance.get('condition')} run "
                         f"{provenance.get('index')}, not the run of its place (copied "
                         f"or moved there?)")
    if not run.summarised_in(row):
        raise StoreError(f"{table_file(path, 'summary')} belongs to {_run_of(row).place(root)} "
                         f"(foreign file)")
    return row, provenance


def runs_by_condition(root: str | Path, cell: Cell, *,
                      config_sha256: str | None = None) -> dict[str, list[Path]]:
    """The run directories of one cell by condition, as :func:`load_summaries` reads them.

    Every condition is a key, in paper order.

    Raises:
        StoreError: as :func:`load_summaries`.
    """
    grouped: dict[str, list[Path]] = {c: [] for c in CONDITIONS}
    for row in load_summaries(root, cell, config_sha256=config_sha256):
        grouped[row["condition"]].append(_run_of(row).place(root))
    return grouped
