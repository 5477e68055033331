"""Where runs and their summaries live: the one module that formats and parses a place.

- A run directory: ``<root>/<profile>/cadence=<s>/<condition>/seed=<NNNN>/`` (:func:`run_dir`).
- Its summary in a results root: ``<results>/<profile>/cadence=<s>/<condition>/seed=<NNNN>.parquet``
  (:func:`result_file`).
- Listings, in the order tables use (condition, then index): :func:`run_dirs` and
  :func:`result_files` of one cell (a profile at a cadence), and :func:`cadences` of a profile;
  :func:`every_result_file`, every result under a tree (results roots inside it too).
- A results root's manifest, each result's commit and the results-changing commits it
  predates (:mod:`repro.manifest`): ``<results>/manifest.csv`` (:func:`manifest_file`).

A place names a run (:func:`run_named`, :func:`result_named`, :func:`index_of`); whether what
lies there is that run is for the store (its files) and the provenance (what made it) to say.
"""

from __future__ import annotations

import contextlib
import re
from pathlib import Path

from repro.errors import StoreError
from repro.experiment import CONDITIONS, Cell, Run, RunError, format_cadence

_SEED = re.compile(r"seed=(\d{4,})")
_CADENCE = "cadence="
RESULT_SUFFIX = ".parquet"
MANIFEST = "manifest.csv"


def cadence_dir(root: str | Path, cell: Cell) -> Path:
    """The directory holding every run (or result) of one cell (a profile at a cadence)."""
    return Path(root) / cell.profile / f"{_CADENCE}{format_cadence(cell.cadence_s)}"


def place_name(run: Run) -> str:
    """The last part of a run's place: ``seed=<NNNN>``."""
    return f"seed={run.index:04d}"


def run_dir(root: str | Path, run: Run) -> Path:
    """A run's directory under a runs root."""
    base = cadence_dir(root, run.cell)
    return base / run.condition / place_name(run)


def result_file(results: str | Path, run: Run) -> Path:
    """The file holding a run's summary under a results root."""
    path = run_dir(results, run)
    return path.with_name(path.name + RESULT_SUFFIX)


def manifest_file(results: str | Path) -> Path:
    """The manifest of a results root (:mod:`repro.manifest`)."""
    return Path(results) / MANIFEST


def index_of(place: str | Path) -> int:
    """The run index a place names: a directory ``seed=NNNN`` or a ``seed=NNNN.parquet``."""
    return int(_SEED.fullmatch(Path(place).stem)[1])


def run_named(place: str | Path) -> Run:
    """The run a run directory's place names, from its last four parts.

    Raises:
        StoreError: the place is not the canonical place of a run (e.g. ``seed=00017``).
    """
    place = Path(place)
    *_, profile, cadence, condition, name = ("",) * 4 + place.parts
    match = _SEED.fullmatch(name)
    try:
        if not (match and cadence.startswith(_CADENCE)):
            raise ValueError
        run = Run(Cell(profile, float(cadence.removeprefix(_CADENCE))), condition,
                  int(match[1]))
    except (ValueError, RunError):
        raise StoreError(f"{place} is not a run's place") from None
    if run_dir(place.parents[3], run) != place:
        raise StoreError(f"{place} is not a run's place (that is {place_name(run)}): a copy "
                         f"under another name would count twice; move it away")
    return run


def result_named(file: str | Path) -> Run:
    """The run a result file's place names (as :func:`run_named`)."""
    file = Path(file)
    with contextlib.suppress(StoreError):
        if file.suffix == RESULT_SUFFIX:
            return run_named(file.with_suffix(""))
    raise StoreError(f"{file} is not a result's place")


def results_root(file: str | Path) -> Path:
    """The results root a result file lies under."""
    return Path(file).parents[3]


def every_result_file(top: str | Path) -> list[Path]:
    """Every file under ``top``, at any depth, whose place is a result's, in path order.

    A results root inside ``top`` (``results/libm`` in ``results``) is listed with it.
    """
    found = []
    for file in Path(top).rglob(f"seed=*{RESULT_SUFFIX}"):
        with contextlib.suppress(StoreError):
            result_named(file)
            found.append(file)
    return sorted(found)


def run_dirs(root: str | Path, cell: Cell) -> list[Path]:
    """Every run directory of one cell, by condition then index.

    Hidden leftovers of killed writers and entries that are not ``seed=<NNNN>`` are skipped.
    """
    return [entry for entry in _listed(root, cell, "") if entry.is_dir()]


def result_files(results: str | Path, cell: Cell) -> list[Path]:
    """Every result file of one cell, by condition then index.

    Raises:
        StoreError: an entry named as a result is not a file.
    """
    found = _listed(results, cell, RESULT_SUFFIX)
    if odd := [entry for entry in found if not entry.is_file()]:
        raise StoreError(f"{odd[0]} is not a file")
    return found


def _listed(root: str | Path, cell: Cell, suffix: str) -> list[Path]:
    """The entries ``seed=<NNNN><suffix>`` of each condition, by condition then index."""
    base = cadence_dir(root, cell)
    found = []
    for rank, condition in enumerate(CONDITIONS):
        for entry in (base / condition).glob(f"seed=*{suffix}"):
            name = entry.name.removesuffix(suffix) if suffix else entry.name
            if (match := _SEED.fullmatch(name)) and entry.name == name + suffix:
                found.append((rank, int(match[1]), entry))
    return [entry for *_, entry in sorted(found)]


def cadences(root: str | Path, *, profile: str) -> list[float]:
    """The cadences with a ``cadence=<s>`` directory under ``<root>/<profile>``, ascending.

    Raises:
        StoreError: an entry ``cadence=...`` does not name a cadence canonically.
    """
    values = []
    for entry in (Path(root) / profile).glob(f"{_CADENCE}*"):
        text = entry.name.removeprefix(_CADENCE)
        try:
            value = float(text)
        except ValueError:
            raise StoreError(f"{entry} is not a cadence directory") from None
        if format_cadence(value) != text:
            raise StoreError(f"{entry} is not a canonical cadence directory name")
        values.append(value)
    return sorted(values)
