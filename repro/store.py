"""Parquet in and out of ``runs/``: one directory per run, written whole or not at all.

A run's directory (its place: :meth:`repro.experiment.Run.place`) holds
``generations.parquet``, ``preferences.parquet``, ``models.parquet``, ``summary.parquet`` (one
row, :data:`repro.summary.SCHEMA`) and ``timing.json``. A run is written into a
hidden temp directory beside its final place, fsynced, then renamed into place, so a directory
under its final name is always whole; leftovers of a killed writer (``.tmp-*``, ``.old-*``) are
ignored by readers; a run's ``.tmp-*`` are removed by the next write of that run, and every
``.old-*`` whose run is in place again by the next write in that directory. A batch writer
claims a run first (:func:`claim`: ``fcntl.flock`` on ``.lock-seed=<NNNN>`` beside it), so two
batches on one root never compute the same run at once. Some runs hold one more table
(:data:`EXTRA_TABLES`): a live run (``repro serve``) ``answers.parquet``, what its people
answered and when; a run with ``run.log_endings`` ``endings.parquet``, how its controllers
past the barrier line left the population.

A run's summary alone, copied out of its directory, is what ``results/`` commits
(:mod:`repro.results_tree`).

Determinism: every Parquet file is written with the same fixed options, one chunk per column and
the provenance (config JSON and its sha256, seed words, package versions, git commit) as sorted
schema metadata, so the same tables and provenance give the same bytes. ``timing.json`` holds the
run's real CPU and wall seconds, which vary between runs; it is outside the determinism contract.

Integrity: Parquet's page checksums cover the data, not the footer that holds the schema and the
provenance. So each file also records ``repro.integrity``, a sha256 over its table name, its
column names and its provenance, checked on every read: a flipped bit there is a
:class:`StoreError` naming the file (and a batch redoes that run). Files written before this key
existed are read without that check.
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import json
import os
import re
import shutil
import sys
import uuid
from collections.abc import Iterator, Mapping
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from repro import layout, summary
from repro.errors import StoreError
from repro.experiment import SCHEMAS, Cell, format_cadence
from repro.files import fsync
from repro.names import RESULT_SUFFIX, TIMING, table_file

TABLES = ("generations", "preferences", "models", "summary")
EXTRA_TABLES = ("answers", "endings")  # written only by the runs that make them (see above)
PROVENANCE_KEYS = ("config", "config_sha256", "condition", "index", "seed", "versions",
                   "git_commit")
_TABLE_KEY = b"repro.table"
_INTEGRITY_KEY = b"repro.integrity"
_OUR_KEYS = (_TABLE_KEY, _INTEGRITY_KEY)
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
_OLD_DIR = re.compile(r"\.old-(.+)-[0-9a-f]{32}")


class RunExistsError(StoreError):
    """The run is already complete and ``force`` was not given."""


class RunBusyError(StoreError):
    """Another writer holds the claim on this run (:func:`claim` without waiting)."""


class _NoPandas:
    """An import finder that refuses pandas."""

    def find_spec(self, name: str, path: object = None, target: object = None) -> None:
        if name == "pandas":
            raise ModuleNotFoundError("pandas is kept out of this process")


def keep_pandas_out() -> None:
    """Keep pandas (about 46 MB) out of a process that only computes and writes runs.

    pyarrow imports pandas at its first array only to ask whether the input is a pandas object;
    a run's tables are built from lists. pyarrow then takes pandas as absent for the whole
    process (``Table.to_pandas`` fails there), so only run processes call this: ``repro run``,
    ``repro replay`` and the batch's workers. Nothing happens if pandas is already imported.
    """
    if "pandas" in sys.modules:
        return
    finder = _NoPandas()
    sys.meta_path.insert(0, finder)
    try:
        pa.array([0])  # pyarrow asks for pandas here, once per process
    finally:
        sys.meta_path.remove(finder)


def one_line(err: BaseException) -> str:
    """Return an exception's message on one line."""
    return " ".join(str(err).split())


def _canonical(name: str, table: pa.Table, schema: pa.Schema) -> pa.Table:
    """Return a one-row table checked against ``schema``, in its order and types."""
    missing = [n for n in schema.names if n not in table.column_names]
    extra = [n for n in table.column_names if n not in schema.names]
    if missing or extra:
        raise StoreError(f"{name} table has missing columns {missing} / unknown columns {extra}")
    if table.num_rows != 1:
        raise StoreError(f"{name} table must have one row, got {table.num_rows}")
    try:
        return table.select(schema.names).cast(schema)
    except (pa.ArrowInvalid, pa.ArrowNotImplementedError) as err:
        raise StoreError(f"{name} table does not fit its schema: {one_line(err)}") from None


def _clean_leftovers(path: Path) -> None:
    """Remove this run's temp directories and every old one whose run is in place again.

    A ``.old-<name>-*`` exists between the two renames of a forced write; once ``<name>`` is
    back it is garbage, whichever run it belonged to.
    """
    for leftover in path.parent.glob(f".tmp-{path.name}-*"):
        _remove(leftover)
    for leftover in path.parent.glob(".old-*"):
        match = _OLD_DIR.fullmatch(leftover.name)
        if match and (path.parent / match[1]).is_dir():
            _remove(leftover)


def _remove(leftover: Path) -> None:
    """Remove a leftover of ours: a symlink itself (not what it points to), or a tree.

    A directory of the tree that is read-only (an old run made so by hand) is made writable.
    """

    def writable_then_again(func, name, _):
        os.chmod(os.path.dirname(name), 0o700)
        func(name)

    with contextlib.suppress(OSError):
        if leftover.is_symlink():
            leftover.unlink()
        else:
            shutil.rmtree(leftover, onerror=writable_then_again)


def _integrity(name: str, columns: list[str], provenance: Mapping[str, str]) -> bytes:
    """Return the sha256 (hex) over a table's name, column names and provenance."""
    text = json.dumps({"columns": list(columns), "provenance": dict(provenance), "table": name},
                      sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest().encode()


def _provenance_of(file: Path, meta: Mapping[bytes, bytes]) -> dict[str, str]:
    """Return the provenance in a file's schema metadata, decoded, or raise StoreError."""
    try:
        return {k.decode(): v.decode() for k, v in meta.items()
                if not k.startswith((b"repro.", b"ARROW:"))}
    except UnicodeDecodeError as err:
        raise StoreError(f"{file} has corrupt provenance (not UTF-8: {one_line(err)})") from None


_TYPES = {**SCHEMAS, "summary": summary.SCHEMA}  # the tables whose column types are known


def _check_types(file: Path, name: str, schema: pa.Schema) -> None:
    """Raise StoreError unless a known table's columns have the types a run writes."""
    expected = _TYPES.get(name)
    if expected is None:
        return
    found = {f.name: f.type for f in schema}
    wrong = [f.name for f in expected if f.name in found and found[f.name] != f.type]
    if wrong:
        raise StoreError(f"{file} has columns of the wrong type ({', '.join(wrong)}): corrupt")


def _verify(file: Path, name: str, columns: list[str], meta: Mapping[bytes, bytes]) -> None:
    """Raise StoreError unless a file is this store's ``name`` table with intact provenance."""
    if meta.get(_TABLE_KEY) != name.encode():
        raise StoreError(f"{file} is not a repro {name} table (foreign file)")
    unknown = [k for k in meta if k.startswith(b"repro.") and k not in _OUR_KEYS]
    if unknown:
        raise StoreError(f"{file} has unknown metadata keys {unknown} (corrupt?)")
    provenance = _provenance_of(file, meta)
    recorded = meta.get(_INTEGRITY_KEY)
    if recorded is not None and recorded != _integrity(name, columns, provenance):
        raise StoreError(f"{file} fails its integrity check: its provenance or schema changed "
                         f"since it was written (corrupt)")


def _lock_of(path: Path) -> Path:
    """The lock file beside a run directory (:func:`claim`)."""
    return path.parent / f".lock-{path.name}"


@contextlib.contextmanager
def claim(path: str | Path, *, wait: bool = True) -> Iterator[None]:
    """Hold the claim on a run while computing and writing it (``fcntl.flock``).

    The lock file ``.lock-<name>`` beside the run is removed when the holder is done; a writer
    that then gets the lock of the removed file finds the run complete (or, if the holder
    failed, computes it: at worst twice, never a torn run, since writes are atomic).

    Args:
        path: the run directory.
        wait: wait for another holder to finish; else raise :class:`RunBusyError` at once.

    Raises:
        RunBusyError: another writer holds the claim and ``wait`` is false.
        StoreError: the lock file cannot be made.

    """
    path = Path(path)
    lock = _lock_of(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o644)
    except OSError as err:
        raise StoreError(f"{lock}: cannot claim the run: {one_line(err)}") from None
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | (0 if wait else fcntl.LOCK_NB))
        except BlockingIOError:
            raise RunBusyError(f"{path} is being computed by another writer") from None
        try:
            yield
        finally:
            with contextlib.suppress(OSError):
                os.unlink(lock)
    finally:
        os.close(fd)


def clear_claim(path: str | Path) -> None:
    """Remove the lock file a killed writer left beside a run, unless someone holds it."""
    path = Path(path)
    lock = _lock_of(path)
    try:
        fd = os.open(lock, os.O_RDWR)
    except OSError:
        return  # none left
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        os.unlink(lock)  # as the holder's own release does (see claim)
    except OSError:
        pass  # held by a live writer (BlockingIOError), or already gone
    finally:
        os.close(fd)


def claimed(path: str | Path) -> bool:
    """Whether a live writer holds the claim on a run now (:func:`claim`)."""
    try:
        fd = os.open(_lock_of(Path(path)), os.O_RDWR)
    except OSError:
        return False  # no lock file: nobody holds it
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return True
    except OSError:
        return False
    finally:
        os.close(fd)  # closing drops a lock this call took
    return False


def write_run(path: str | Path, tables: Mapping[str, pa.Table], *,
              provenance: Mapping[str, str], timing: Mapping[str, float],
              force: bool = False) -> None:
    """Write a run directory whole, atomically.

    Args:
        path: the run directory (:meth:`repro.experiment.Run.place`).
        tables: the four tables of :data:`TABLES` (and those of :data:`EXTRA_TABLES` the
            run makes, written the same way); ``summary`` must fit
            :data:`repro.summary.SCHEMA` with one row (columns are reordered
            and safely cast to it; its values are the caller's to check).
        provenance: string metadata with at least :data:`PROVENANCE_KEYS`; keys starting
            with ``repro.`` or ``ARROW:`` are reserved.
        timing: real seconds spent (e.g. CPU, wall), written to ``timing.json``.
        force: replace a complete run, or a directory holding files a run does not write
            (:func:`foreign_files`; without force they stop the write). The old directory
            stays in place until the new one is written whole; it is then swapped out by two
            renames and removed.

    Raises:
        RunExistsError: the run is complete and ``force`` is false.
        StoreError: the tables or provenance are malformed, the directory holds files that
            are not a run's (without ``force``), or the write failed.

    """
    path = Path(path)
    extra = [name for name in EXTRA_TABLES if name in tables]
    if sorted(tables) != sorted((*TABLES, *extra)):
        raise StoreError(f"{path}: a run needs exactly the tables {', '.join(TABLES)} "
                         f"(some runs also {', '.join(EXTRA_TABLES)}); "
                         f"got {', '.join(sorted(tables))}")
    missing = [k for k in PROVENANCE_KEYS if k not in provenance]
    reserved = [k for k in provenance if k.startswith(("repro.", "ARROW:"))]
    if missing or reserved:
        raise StoreError(f"{path}: provenance lacks {missing} or uses reserved keys {reserved}")
    if not force and is_complete(path):
        raise RunExistsError(f"{path} is already a complete run (use --force to replace it)")
    if not force and (odd := foreign_files(path)):
        raise StoreError(f"{path} holds files a run does not write ({', '.join(odd)}): move "
                         f"them away, or use --force to replace the directory")
    canonical = {name: tables[name] for name in (*TABLES, *extra)}
    canonical["summary"] = _canonical("summary", tables["summary"], summary.SCHEMA)
    provenance = {k: str(provenance[k]) for k in sorted(provenance)}
    meta = {k.encode(): v.encode() for k, v in provenance.items()}

    tmp = path.parent / f".tmp-{path.name}-{uuid.uuid4().hex}"
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp.mkdir()
        for name, table in canonical.items():
            table = table.combine_chunks().replace_schema_metadata(
                {**meta, _TABLE_KEY: name.encode(),
                 _INTEGRITY_KEY: _integrity(name, table.column_names, provenance)})
            pq.write_table(table, table_file(tmp, name), **_WRITE_OPTIONS)
            fsync(table_file(tmp, name))
        (tmp / TIMING).write_text(json.dumps(dict(timing), sort_keys=True, indent=1) + "\n")
        fsync(tmp / TIMING)
        fsync(tmp)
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
        fsync(path.parent)
    except (OSError, pa.ArrowException) as err:
        shutil.rmtree(tmp, ignore_errors=True)
        if not force and is_complete(path):
            raise RunExistsError(f"{path} was completed by another writer") from None
        raise StoreError(f"{path}: writing the run failed: {one_line(err)}") from None
    _clean_leftovers(path)


def foreign_files(path: str | Path) -> list[str]:
    """The names in a run directory that no run writes (a directory not there: none)."""
    ours = {*(f"{name}{RESULT_SUFFIX}" for name in (*TABLES, *EXTRA_TABLES)), TIMING}
    try:
        return sorted(entry.name for entry in Path(path).iterdir() if entry.name not in ours)
    except (FileNotFoundError, NotADirectoryError):
        return []


def _open(file: Path, name: str) -> pq.ParquetFile:
    """Open ``file`` as this store's table ``name``, or raise StoreError."""
    if not file.is_file():
        raise StoreError(f"{file} is {'not a file' if file.exists() else 'missing'}")
    try:
        parquet = pq.ParquetFile(file, page_checksum_verification=True)
        schema = parquet.schema_arrow
    except (OSError, pa.ArrowException, UnicodeDecodeError, ValueError) as err:
        raise StoreError(f"{file} is not a readable Parquet file (corrupt): "
                         f"{one_line(err)}") from None
    _verify(file, name, schema.names, schema.metadata or {})
    _check_types(file, name, schema)
    return parquet


def _read(file: Path, name: str) -> pa.Table:
    """Read ``file``, this store's table ``name``, whole, verifying its page checksums."""
    try:
        table = _open(file, name).read()
    except (OSError, pa.ArrowException, UnicodeDecodeError, ValueError) as err:
        raise StoreError(f"{file} is corrupt: {one_line(err)}") from None
    # the footer holds the metadata twice (plain and in ARROW:schema); readers see either
    _verify(file, name, table.column_names, table.schema.metadata or {})
    _check_types(file, name, table.schema)
    return summary.current(file, table) if name == "summary" else table


def read_table(path: str | Path, name: str) -> pa.Table:
    """Return one table of a run directory (one of :data:`TABLES` or :data:`EXTRA_TABLES`), checked.

    Raises:
        StoreError: the directory or the file is missing, corrupt or foreign.

    """
    if name not in TABLES + EXTRA_TABLES:
        raise StoreError(f"no table {name!r} in a run (known: {', '.join(TABLES + EXTRA_TABLES)})")
    path = Path(path)
    if not path.is_dir():
        raise StoreError(f"{path} is not a run directory")
    return _read(table_file(path, name), name)


def read_run(path: str | Path) -> dict[str, pa.Table]:
    """Return the four tables of a run directory, each read whole and checked.

    Raises:
        StoreError: the directory or a file is missing, corrupt or foreign.

    """
    tables = {name: read_table(path, name) for name in TABLES}
    _one_run(path, {name: table.schema for name, table in tables.items()})
    return tables


def _one_run(path: str | Path, schemas: Mapping[str, pa.Schema]) -> None:
    """Raise StoreError unless each table carries one run's provenance (seed, config, ...)."""
    keys = ("config_sha256", "seed", "condition", "index")
    seen = {}
    for name, schema in schemas.items():
        meta = schema.metadata or {}
        seen[name] = tuple(meta.get(k.encode()) for k in keys)
    if len(set(seen.values())) > 1:
        odd = sorted(seen, key=lambda n: list(seen.values()).count(seen[n]))[0]
        raise StoreError(f"{table_file(path, odd)} belongs to another run than the "
                         f"rest of {path} (foreign file)")


def read_extras(path: str | Path) -> dict[str, pa.Table]:
    """Return the :data:`EXTRA_TABLES` a run directory holds (often none).

    Raises:
        StoreError: a file is there but corrupt or foreign.

    """
    path = Path(path)
    extras = {name: read_table(path, name) for name in EXTRA_TABLES
              if table_file(path, name).exists()}
    if extras:
        _one_run(path, {name: table.schema
                        for name, table in {"summary": read_table(path, "summary"),
                                            **extras}.items()})
    return extras


def _row(file: Path, table: pa.Table) -> dict:
    try:
        return table.to_pylist()[0]
    except (UnicodeDecodeError, pa.ArrowException) as err:
        raise StoreError(f"{file} is corrupt: {one_line(err)}") from None


def summary_file(file: str | Path) -> tuple[dict, dict[str, str]]:
    """Return a summary file's row and provenance, checked (a run's or a saved copy)."""
    file = Path(file)
    table = _read(file, "summary")
    return _row(file, table), _provenance_of(file, table.schema.metadata or {})


def read_summary(path: str | Path) -> dict:
    """Return the one summary row of a run as a dict of Python values."""
    return _row(table_file(path, "summary"), read_table(path, "summary"))


def read_provenance(path: str | Path) -> dict[str, str]:
    """Return the provenance recorded in a run's files (read from ``summary.parquet``)."""
    file = table_file(path, "summary")
    return _provenance_of(file, _open(file, "summary").schema_arrow.metadata)


def read_timing(path: str | Path) -> dict[str, float]:
    """Return the real seconds a run took (``timing.json``, outside the determinism contract)."""
    file = Path(path) / TIMING
    try:
        timing = json.loads(file.read_text())
    except (OSError, ValueError, RecursionError) as err:  # Recursion: nested past reading
        raise StoreError(f"{file} is not readable timing JSON: {one_line(err)}") from None
    if not isinstance(timing, dict):
        raise StoreError(f"{file} is not a JSON object")
    return timing


def is_complete(path: str | Path) -> bool:
    """Tell whether ``path`` is a whole run whose four tables all read back and check."""
    try:
        read_run(path)
    except StoreError:
        return False
    return True


def a_configuration(root: str | Path, cell: Cell, *,
                    besides: Path | None = None) -> tuple[Path, str] | None:
    """A run of one cell under ``root`` (not ``besides``) and its config sha256.

    The first readable one: the runs there agree, or every study refuses them already.
    """
    for path in layout.run_dirs(root, cell):
        if path != besides:
            with contextlib.suppress(StoreError):
                return path, read_provenance(path).get("config_sha256", "none")
    return None


def one_configuration(shas: Mapping[str, Path], cell: Cell) -> None:
    """Raise StoreError if runs (a path each, by config sha256) come from several configs."""
    if len(shas) > 1:
        examples = " and ".join(map(str, list(shas.values())[:2]))
        raise StoreError(f"runs of {cell.profile} at cadence {format_cadence(cell.cadence_s)} "
                         f"come from {len(shas)} configurations, e.g. {examples}")
