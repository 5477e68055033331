"""A tree of runs or results: its listings (its file names: :mod:`repro.names`).

A run's own place is its :class:`~repro.experiment.Run`'s (:meth:`~repro.experiment.Run.place`,
:meth:`~repro.experiment.Run.result_file`; read back by :meth:`~repro.experiment.Run.at`):

- A run directory: ``<root>/<profile>/cadence=<s>/<condition>/seed=<NNNN>/``.
- Its summary in a results root:
  ``<results>/<profile>/cadence=<s>/<condition>/seed=<NNNN>.parquet``.
- Listings, in the order tables use (:attr:`~repro.experiment.Run.order`): :func:`run_dirs`
  and :func:`result_files` of one cell (a profile at a cadence), and :func:`cadences` of a
  profile; :func:`every_result_file`, every result under a tree (results roots inside it too).
- A results root's manifest, each result's commit and the results-changing commits it
  predates (:mod:`repro.manifest`): ``<results>/manifest.csv`` (:func:`manifest_file`).

Whether what lies at a place is that run is for the store (its files) and the provenance (what
made it) to say.
"""

from __future__ import annotations

import contextlib
from pathlib import Path

from repro.errors import StoreError
from repro.experiment import CONDITIONS, Cell, Run, format_cadence, order
from repro.names import CADENCE_PREFIX, MANIFEST, PLACE_NAME, RESULT_SUFFIX, SEED_PREFIX


def manifest_file(results: str | Path) -> Path:
    """The manifest of a results root (:mod:`repro.manifest`)."""
    return Path(results) / MANIFEST


def index_of(place: str | Path) -> int:
    """The run index a place names: a directory ``seed=NNNN`` or a ``seed=NNNN.parquet``."""
    return int(PLACE_NAME.fullmatch(Path(place).stem)[1])


def results_root(file: str | Path) -> Path:
    """The results root a result file lies under."""
    return Path(file).parents[3]


def every_result_file(top: str | Path) -> list[Path]:
    """Every file under ``top``, at any depth, whose place is a result's, in path order.

    A results root inside ``top`` (``results/libm`` in ``results``) is listed with it.
    """
    found = []
    for file in Path(top).rglob(f"{SEED_PREFIX}*{RESULT_SUFFIX}"):
        with contextlib.suppress(StoreError):
            Run.saved_at(file)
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
    base = cell.place(root)
    found = []
    for condition in CONDITIONS:
        for entry in (base / condition).glob(f"{SEED_PREFIX}*{suffix}"):
            name = entry.name.removesuffix(suffix) if suffix else entry.name
            if (match := PLACE_NAME.fullmatch(name)) and entry.name == name + suffix:
                found.append((order(condition, int(match[1])), entry))
    return [entry for _, entry in sorted(found)]


def cadences(root: str | Path, *, profile: str) -> list[float]:
    """The cadences with a ``cadence=<s>`` directory under ``<root>/<profile>``, ascending.

    Raises:
        StoreError: an entry ``cadence=...`` does not name a cadence canonically.
    """
    values = []
    for entry in (Path(root) / profile).glob(f"{CADENCE_PREFIX}*"):
        text = entry.name.removeprefix(CADENCE_PREFIX)
        try:
            value = float(text)
        except ValueError:
            raise StoreError(f"{entry} is not a cadence directory") from None
        if format_cadence(value) != text:
            raise StoreError(f"{entry} is not a canonical cadence directory name")
        values.append(value)
    return sorted(values)
