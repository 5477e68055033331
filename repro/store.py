"""Parquet in and out of ``runs/``: one directory per run, written whole or not at all.

Layout: ``<root>/<profile>/cadence=<s>/<condition>/seed=<NNNN>/`` holding
``generations.parquet``, ``preferences.parquet``, ``models.parquet``, ``summary.parquet`` (one
row, :data:`SUMMARY_SCHEMA`) and ``timing.json``. A run is written into a hidden temp directory
beside its final place, fsynced, then renamed into place, so a directory under its final name is
always whole; leftovers of a killed writer (``.tmp-*``, ``.old-*``) are ignored by readers and
removed by the next write of that run.

Results: a run's ``summary.parquet`` alone, copied to
``<results>/<profile>/cadence=<s>/<condition>/seed=<NNNN>.parquet`` (:func:`save_summary`), is
small enough to commit; tables can be built from those files (:func:`load_summaries` with
``results``), so a later batch only adds the runs that are missing.

Determinism: every Parquet file is written with the same fixed options, one chunk per column and
the provenance (config JSON and its sha256, seed words, package versions, git commit) as sorted
schema metadata, so the same tables and provenance give the same bytes. ``timing.json`` holds the
run's real CPU and wall seconds, which vary between runs; it is outside the determinism contract.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import uuid
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from repro.seeding import CONDITIONS

TABLES = ("generations", "preferences", "models", "summary")
TIMING = "timing.json"
SIDES = ("left", "right", "none")
PROVENANCE_KEYS = ("config", "config_sha256", "seed", "versions", "git_commit")
SUMMARY_SCHEMA = pa.schema([
    ("profile", pa.string()),
    ("condition", pa.string()),
    ("cadence_s", pa.float64()),
    ("index", pa.int64()),
    ("success", pa.bool_()),
    ("success_any_step", pa.bool_()),
    ("success_each_generation", pa.bool_()),
    ("success_final_each_generation", pa.bool_()),
    ("generations", pa.int64()),
    ("generations_collective", pa.int64()),
    ("side", pa.string()),
    ("evaluations", pa.int64()),
    ("preferences", pa.int64()),
    ("shared_agree", pa.int64()),
    ("shared_disagree", pa.int64()),
    ("spearman_sigma_x_median", pa.float64()),
    ("agree_u0_median", pa.float64()),
])
READINGS = ("any_step", "each_generation", "final_each_generation")
NULLABLE = ("spearman_sigma_x_median", "agree_u0_median")  # null: no model in the whole run
_TABLE_KEY = b"repro.table"
_WRITE_OPTIONS = {
    "version": "2.6",
    "compression": "zstd",
    "compression_level": 3,
    "use_dictionary": True,
    "write_statistics": True,
    "data_page_version": "1.0",
    "store_schema": True,
    "write_page_checksum": True,
}
_SEED_DIR = re.compile(r"seed=(\d{4,})")


class StoreError(RuntimeError):
    """A run directory or file is missing, corrupt, foreign or in the way; names the path."""


class RunExistsError(StoreError):
    """The run is already complete and ``force`` was not given."""


def format_cadence(cadence_s: float) -> str:
    """Return the canonical text of a cadence in a directory name: ``60``, ``7.5``."""
    return np.format_float_positional(float(cadence_s), trim="-")


def cadence_dir(root: str | Path, *, profile: str, cadence_s: float) -> Path:
    """Return the directory holding every run of one profile at one cadence."""
    return Path(root) / profile / f"cadence={format_cadence(cadence_s)}"


def run_dir(root: str | Path, *, profile: str, cadence_s: float, condition: str,
            index: int) -> Path:
    """Return the directory of run ``index`` of (profile, cadence, condition)."""
    if condition not in CONDITIONS:
        raise StoreError(f"unknown condition {condition!r} (known: {', '.join(CONDITIONS)})")
    if index < 0:
        raise StoreError(f"run index must be >= 0, got {index}")
    return cadence_dir(root, profile=profile, cadence_s=cadence_s) / condition / f"seed={index:04d}"


def _line(err: BaseException) -> str:
    """Return an exception's message on one line."""
    return " ".join(str(err).split())


def _canonical_summary(table: pa.Table) -> pa.Table:
    """Return the summary table checked, in :data:`SUMMARY_SCHEMA`'s order and types."""
    missing = [n for n in SUMMARY_SCHEMA.names if n not in table.column_names]
    extra = [n for n in table.column_names if n not in SUMMARY_SCHEMA.names]
    if missing or extra:
        raise StoreError(f"summary table has missing columns {missing} / unknown columns {extra}")
    if table.num_rows != 1:
        raise StoreError(f"summary table must have one row, got {table.num_rows}")
    try:
        table = table.select(SUMMARY_SCHEMA.names).cast(SUMMARY_SCHEMA)
    except (pa.ArrowInvalid, pa.ArrowNotImplementedError) as err:
        raise StoreError(f"summary table does not fit the summary schema: {_line(err)}") from None
    row = table.to_pylist()[0]
    if any(value is None for key, value in row.items() if key not in NULLABLE):
        raise StoreError(f"summary table has nulls: {row}")
    if row["condition"] not in CONDITIONS or row["side"] not in SIDES:
        raise StoreError(f"summary table has condition {row['condition']!r}, side {row['side']!r}")
    return table


def _fsync(path: Path) -> None:
    """Flush a file or directory to disk."""
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _clean_leftovers(path: Path) -> None:
    """Remove temp and old directories that killed writers of this run left beside it."""
    for pattern in (f".tmp-{path.name}-*", f".old-{path.name}-*"):
        for leftover in path.parent.glob(pattern):
            shutil.rmtree(leftover, ignore_errors=True)


def write_run(path: str | Path, tables: Mapping[str, pa.Table], *,
              provenance: Mapping[str, str], timing: Mapping[str, float],
              force: bool = False) -> None:
    """Write a run directory whole, atomically.

    Args:
        path: the run directory (:func:`run_dir`).
        tables: exactly the four tables of :data:`TABLES`; ``summary`` must fit
            :data:`SUMMARY_SCHEMA` (columns are reordered and safely cast to it).
        provenance: string metadata with at least :data:`PROVENANCE_KEYS`; keys starting
            with ``repro.`` or ``ARROW:`` are reserved.
        timing: real seconds spent (e.g. CPU, wall), written to ``timing.json``.
        force: replace a complete run. The old directory stays in place until the new one is
            written whole; it is then swapped out by two renames and removed.

    Raises:
        RunExistsError: the run is complete and ``force`` is false.
        StoreError: the tables or provenance are malformed, or the write failed.

    """
    path = Path(path)
    if sorted(tables) != sorted(TABLES):
        raise StoreError(f"{path}: a run needs exactly the tables {', '.join(TABLES)}; "
                         f"got {', '.join(sorted(tables))}")
    missing = [k for k in PROVENANCE_KEYS if k not in provenance]
    reserved = [k for k in provenance if k.startswith(("repro.", "ARROW:"))]
    if missing or reserved:
        raise StoreError(f"{path}: provenance lacks {missing} or uses reserved keys {reserved}")
    if not force and is_complete(path):
        raise RunExistsError(f"{path} is already a complete run (use force to replace it)")
    canonical = {name: tables[name] for name in TABLES}
    canonical["summary"] = _canonical_summary(tables["summary"])
    meta = {k.encode(): str(provenance[k]).encode() for k in sorted(provenance)}

    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.parent / f".tmp-{path.name}-{uuid.uuid4().hex}"
    try:
        tmp.mkdir()
        for name, table in canonical.items():
            table = table.combine_chunks().replace_schema_metadata(
                {**meta, _TABLE_KEY: name.encode()})
            pq.write_table(table, tmp / f"{name}.parquet", **_WRITE_OPTIONS)
            _fsync(tmp / f"{name}.parquet")
        (tmp / TIMING).write_text(json.dumps(dict(timing), sort_keys=True, indent=1) + "\n")
        _fsync(tmp / TIMING)
        _fsync(tmp)
        old = path.parent / f".old-{path.name}-{uuid.uuid4().hex}"
        if path.exists():
            if not force and is_complete(path):  # another writer finished first
                raise FileExistsError(path)
            os.rename(path, old)
        try:
            os.rename(tmp, path)
        except OSError:
            if old.exists() and not path.exists():
                os.rename(old, path)
            raise
        _fsync(path.parent)
    except (OSError, pa.ArrowException) as err:
        shutil.rmtree(tmp, ignore_errors=True)
        if not force and is_complete(path):
            raise RunExistsError(f"{path} was completed by another writer") from None
        raise StoreError(f"{path}: writing the run failed: {_line(err)}") from None
    _clean_leftovers(path)


def _open(path: Path, name: str) -> pq.ParquetFile:
    """Open ``<path>/<name>.parquet`` as one of this store's files, or raise StoreError."""
    file = path / f"{name}.parquet"
    if not file.is_file():
        raise StoreError(f"{file} is missing")
    try:
        parquet = pq.ParquetFile(file, page_checksum_verification=True)
    except (OSError, pa.ArrowException) as err:
        raise StoreError(f"{file} is not a readable Parquet file: {_line(err)}") from None
    meta = parquet.schema_arrow.metadata or {}
    if meta.get(_TABLE_KEY) != name.encode():
        raise StoreError(f"{file} is not a repro {name} table (foreign file)")
    return parquet


def _read(path: Path, name: str) -> pa.Table:
    """Read ``<path>/<name>.parquet`` whole, verifying its page checksums."""
    try:
        return _open(path, name).read()
    except (OSError, pa.ArrowException) as err:
        raise StoreError(f"{path / (name + '.parquet')} is corrupt: {_line(err)}") from None


def read_run(path: str | Path) -> dict[str, pa.Table]:
    """Return the four tables of a run directory, each read whole and checked.

    Raises:
        StoreError: the directory or a file is missing, corrupt or foreign.

    """
    path = Path(path)
    if not path.is_dir():
        raise StoreError(f"{path} is not a run directory")
    tables = {name: _read(path, name) for name in TABLES}
    _check_summary(path, tables["summary"])
    return tables


def _check_summary(path: Path, table: pa.Table) -> None:
    """Raise StoreError unless the summary table fits :data:`SUMMARY_SCHEMA` with one row."""
    if not table.schema.remove_metadata().equals(SUMMARY_SCHEMA) or table.num_rows != 1:
        raise StoreError(f"{path / 'summary.parquet'} does not hold one summary row")


def read_summary(path: str | Path) -> dict:
    """Return the one summary row of a run as a dict of Python values."""
    path = Path(path)
    table = _read(path, "summary")
    _check_summary(path, table)
    return table.to_pylist()[0]


def read_provenance(path: str | Path) -> dict[str, str]:
    """Return the provenance recorded in a run's files (read from ``summary.parquet``)."""
    path = Path(path)
    meta = _open(path, "summary").schema_arrow.metadata
    return {k.decode(): v.decode() for k, v in meta.items()
            if not k.startswith((b"repro.", b"ARROW:"))}


def read_timing(path: str | Path) -> dict[str, float]:
    """Return the real seconds a run took (``timing.json``, outside the determinism contract)."""
    file = Path(path) / TIMING
    try:
        return json.loads(file.read_text())
    except (OSError, ValueError) as err:
        raise StoreError(f"{file} is not readable timing JSON: {_line(err)}") from None


def is_complete(path: str | Path) -> bool:
    """Tell whether ``path`` is a whole run whose four tables all read back and check."""
    try:
        read_run(path)
    except StoreError:
        return False
    return True


def run_dirs(root: str | Path, *, profile: str, cadence_s: float) -> list[Path]:
    """Return every run directory under one profile and cadence, by condition then index.

    Hidden leftovers of killed writers and entries that are not ``seed=<NNNN>`` are skipped.
    """
    base = cadence_dir(root, profile=profile, cadence_s=cadence_s)
    found = []
    for rank, condition in enumerate(CONDITIONS):
        for entry in (base / condition).glob("seed=*"):
            match = _SEED_DIR.fullmatch(entry.name)
            if match and entry.is_dir():
                found.append((rank, int(match[1]), entry))
    return [entry for *_, entry in sorted(found)]


def cadences(root: str | Path, *, profile: str) -> list[float]:
    """Return the cadences with a ``cadence=<s>`` directory under ``<root>/<profile>``."""
    values = []
    for entry in (Path(root) / profile).glob("cadence=*"):
        text = entry.name.removeprefix("cadence=")
        try:
            value = float(text)
        except ValueError:
            raise StoreError(f"{entry} is not a cadence directory") from None
        if format_cadence(value) != text:
            raise StoreError(f"{entry} is not a canonical cadence directory name")
        values.append(value)
    return sorted(values)


def result_file(results: str | Path, *, profile: str, cadence_s: float, condition: str,
                index: int) -> Path:
    """Return the file holding run ``index``'s summary under a results root."""
    path = run_dir(results, profile=profile, cadence_s=cadence_s, condition=condition,
                   index=index)
    return path.with_name(path.name + ".parquet")


def save_summary(path: str | Path, results: str | Path) -> Path:
    """Copy a complete run's summary into ``results``; a result already there is kept.

    Returns:
        The result file.

    Raises:
        StoreError: the run is not complete, or the result there is another run's.

    """
    path = Path(path)
    row = read_run(path)["summary"].to_pylist()[0]
    target = result_file(results, profile=row["profile"], cadence_s=row["cadence_s"],
                         condition=row["condition"], index=row["index"])
    if target.exists():
        if read_result(target)[0] != row:
            raise StoreError(f"{target} holds another run than {path} (remove it to replace it)")
        return target
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        tmp = target.with_name(f".tmp-{target.name}-{uuid.uuid4().hex}")
        shutil.copyfile(path / "summary.parquet", tmp)
        _fsync(tmp)
        os.rename(tmp, target)
    except OSError as err:
        raise StoreError(f"{target}: saving the summary failed: {_line(err)}") from None
    return target


def read_result(file: str | Path) -> tuple[dict, dict[str, str]]:
    """Return a result file's summary row and provenance, checked against its name."""
    file = Path(file)
    if not file.is_file():
        raise StoreError(f"{file} is missing")
    try:
        parquet = pq.ParquetFile(file, page_checksum_verification=True)
        table = parquet.read()
    except (OSError, pa.ArrowException) as err:
        raise StoreError(f"{file} is not a readable Parquet file: {_line(err)}") from None
    meta = table.schema.metadata or {}
    if meta.get(_TABLE_KEY) != b"summary":
        raise StoreError(f"{file} is not a repro summary (foreign file)")
    _check_summary(file.parent, table)
    row = table.to_pylist()[0]
    expected = result_file(file.parents[3], profile=row["profile"], cadence_s=row["cadence_s"],
                           condition=row["condition"], index=row["index"])
    if expected != file:
        raise StoreError(f"{file} belongs to {expected} (foreign file)")
    provenance = {k.decode(): v.decode() for k, v in meta.items()
                  if not k.startswith((b"repro.", b"ARROW:"))}
    return row, provenance


def result_files(results: str | Path, *, profile: str, cadence_s: float) -> list[Path]:
    """Return every result file of one profile and cadence, by condition then index."""
    base = cadence_dir(results, profile=profile, cadence_s=cadence_s)
    found = []
    for rank, condition in enumerate(CONDITIONS):
        for entry in (base / condition).glob("seed=*.parquet"):
            match = _SEED_DIR.fullmatch(entry.name.removesuffix(".parquet"))
            if match and entry.is_file():
                found.append((rank, int(match[1]), entry))
    return [entry for *_, entry in sorted(found)]


def load_summaries(root: str | Path, *, profile: str, cadence_s: float,
                   results: str | Path | None = None, runs: int | None = None) -> list[dict]:
    """Return the summaries of one profile and cadence, each run or result file checked whole.

    Args:
        root: the runs root.
        profile: the profile name.
        cadence_s: the cadence.
        results: also read the result files under this root; a run found in both counts once.
        runs: only run indices ``0 .. runs - 1`` (all by default).

    Returns:
        Summary rows by condition order then index.

    Raises:
        StoreError: a run or result is corrupt or foreign, a summary does not match its place,
            or the runs were made with different configurations (config sha256).

    """
    found: dict[tuple[str, int], dict] = {}
    shas: dict[str, Path] = {}
    sources = [] if results is None else [
        (file, *read_result(file)) for file in result_files(results, profile=profile,
                                                             cadence_s=cadence_s)]
    for path in run_dirs(root, profile=profile, cadence_s=cadence_s):
        row = read_run(path)["summary"].to_pylist()[0]
        expected = run_dir(root, profile=row["profile"], cadence_s=row["cadence_s"],
                           condition=row["condition"], index=row["index"])
        if expected != path:
            raise StoreError(f"{path / 'summary.parquet'} belongs to {expected} (foreign file)")
        sources.append((path, row, read_provenance(path)))
    for path, row, provenance in sources:
        if runs is not None and row["index"] >= runs:
            continue
        found.setdefault((row["condition"], row["index"]), row)
        shas.setdefault(provenance.get("config_sha256", "none"), path)
    if len(shas) > 1:
        examples = " and ".join(map(str, list(shas.values())[:2]))
        raise StoreError(f"runs of {profile} at cadence {format_cadence(cadence_s)} come from "
                         f"{len(shas)} configurations, e.g. {examples}")
    return [found[key] for key in sorted(found, key=lambda k: (CONDITIONS.index(k[0]), k[1]))]
