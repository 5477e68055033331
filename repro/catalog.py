"""Every run saved under a root as one tidy table: a row per run, its study switches as columns.

:func:`load_results` reads each result file (``<results>/<profile>/cadence=<s>/<condition>/
seed=<NNNN>.parquet``) and each complete run directory found anywhere under a root, checked as
:mod:`repro.results_tree` and :mod:`repro.store` check them, and gives one row per run: its
summary (:data:`repro.summary.SCHEMA`), the study switches of the config that made it
(:data:`SWITCHES`, each filled with its default where the recorded config leaves it out, as a
config's JSON does), a few more of its settings (:data:`SETTINGS`) and where it lies.

A root may hold other roots (``results/libm``, the paper profile in libm arithmetic, beside
``results/paper``): the key of a row (:data:`KEY`) starts with the root the run is saved in,
so two roots that both hold a profile ``paper`` give no duplicate keys.
"""

from __future__ import annotations

import dataclasses
import json
import os
import typing
from pathlib import Path
from typing import TYPE_CHECKING

from repro import layout, results_tree, store, summary
from repro.config import Config, from_dict
from repro.errors import StoreError
from repro.experiment import Run, order, users
from repro.names import RESULT_SUFFIX, SEED_PREFIX, table_file

if TYPE_CHECKING:
    import pandas as pd
    import pyarrow as pa

KEY = ("root", "profile", "cadence_s", "condition", "index")  # one row per key
PLACE = ("root", "file")  # where a run lies: its root, and its result file or run directory
RENAMED = {"score.source": "score_source"}  # a switch whose field name alone says too little
SETTINGS = {  # not switches, but what a reader groups runs by: column -> config key
    "duration_s": "run.duration_s", "success_rule": "run.success_rule",
    "steps": "physics.steps",
}
MORE = ("condition_users", "config_sha256")  # users in the run's condition; its config's hash


def _switch_fields() -> dict[str, tuple[str, dataclasses.Field]]:
    """Every study switch of a config: column -> (dotted key, its field)."""
    found = {}
    for section, cls in typing.get_type_hints(Config).items():
        if not dataclasses.is_dataclass(cls):
            continue
        for f in dataclasses.fields(cls):
            if f.metadata.get("switch"):
                key = f"{section}.{f.name}"
                found[RENAMED.get(key, f.name)] = (key, f)
    return found


def switches() -> dict[str, str]:
    """The study switches as columns: column name -> dotted config key (e.g. ``users``)."""
    return {name: key for name, (key, _) in _switch_fields().items()}


def _value(config: Config, key: str) -> object:
    """A config's value of a dotted key."""
    section, name = key.split(".")
    return getattr(getattr(config, section), name)


def columns() -> tuple[str, ...]:
    """Every column of :func:`load_results`, in order: key, summary, config, file."""
    after = [n for n in summary.SCHEMA.names if n not in KEY]
    return (*KEY, *after, *switches(), *SETTINGS, *MORE, "file")


def _schema() -> pa.Schema:
    """The table's column types: the summary's, then each switch's and setting's."""
    import pyarrow as pa

    kinds = {bool: pa.bool_(), int: pa.int64(), float: pa.float64(), str: pa.string()}
    types = {f.name: f.type for f in summary.SCHEMA}
    for name, (_, f) in _switch_fields().items():
        types[name] = kinds[type(f.default)]
    types |= {"duration_s": pa.float64(), "success_rule": pa.string(), "steps": pa.int64(),
              "root": pa.string(), "condition_users": pa.int64(),
              "config_sha256": pa.string(), "file": pa.string()}
    return pa.schema([(name, types[name]) for name in columns()])


def _places(root: Path) -> list[tuple[Path, Path, bool]]:
    """Each result file and complete run directory under ``root``: (place, its root, a run?)."""
    found = []
    for directory, names, files in os.walk(root):
        names[:] = sorted(n for n in names if not n.startswith("."))  # leftovers of writers
        here = Path(directory)
        for name in sorted(files):
            if name.startswith(SEED_PREFIX) and name.endswith(RESULT_SUFFIX):
                found.append((here / name, layout.results_root(here / name), False))
            elif name == table_file(here, "summary").name and here.name.startswith(SEED_PREFIX):
                if store.is_complete(here):
                    found.append((here, here.parents[3], True))
    return found


def _read(place: Path, is_run: bool) -> tuple[dict, dict[str, str]]:
    """A place's summary row and provenance, checked against the place."""
    if not is_run:
        return results_tree.read_result(place)
    row = store.read_run(place)["summary"].to_pylist()[0]
    if not Run.at(place).summarised_in(row):
        raise StoreError(f"{table_file(place, 'summary')} belongs to another run's place "
                         f"(foreign file)")
    return row, store.read_provenance(place)


def _config(provenance: dict[str, str], place: Path, seen: dict[str, Config]) -> Config:
    """The config a run records (every switch at its default where the JSON leaves it out)."""
    sha = provenance.get("config_sha256", "")
    if sha not in seen:
        try:
            seen[sha] = from_dict(json.loads(provenance["config"]))
        except (KeyError, ValueError) as err:
            raise StoreError(f"{place}: its recorded config cannot be read ({err})") from None
    return seen[sha]


def load_results(root: str | Path = "results") -> pd.DataFrame:
    """Every run saved under ``root``, one row each, sorted by :data:`KEY`.

    Args:
        root: a results root (``results``), a runs root (``runs``), or a directory holding
            several (each run's own root is its ``root`` column).

    Returns:
        A DataFrame with the columns of :func:`columns`: :data:`KEY`, the rest of the run's
        summary, the study switches (:func:`switches`) and :data:`SETTINGS` of its config,
        ``condition_users`` (how many users its condition had), ``config_sha256`` and
        ``file`` (its result file or run directory). A summary made before its later columns
        existed has them null (NaN).

    Raises:
        StoreError: ``root`` is not a directory, or a summary is corrupt, foreign to its
            place, or a run is there twice (which cannot be: one place per key).
    """
    import pandas as pd  # first: a table made after pandas is imported can become a frame
    import pyarrow as pa

    root = Path(root)
    if not root.is_dir():
        raise StoreError(f"{root} is not a directory of saved runs")
    seen: dict[str, Config] = {}
    rows, keys = [], {}
    named = switches()
    for place, its_root, is_run in _places(root):
        row, provenance = _read(place, is_run)
        config = _config(provenance, place, seen)
        row = {**dict.fromkeys(summary.SCHEMA.names), **row}  # an older one's later: null
        row |= {"root": its_root.as_posix(), "file": place.as_posix(),
                "config_sha256": provenance.get("config_sha256"),
                "condition_users": len(users(row["condition"], config.clients))}
        row |= {name: _value(config, key) for name, key in {**named, **SETTINGS}.items()}
        key = tuple(row[k] for k in KEY)
        if key in keys:
            raise StoreError(f"{place} and {keys[key]} are one run saved twice under one root")
        keys[key] = place
        rows.append(row)
    rows.sort(key=lambda r: (r["root"], r["profile"], r["cadence_s"],
                             *order(r["condition"], r["index"])))
    table = pa.Table.from_pylist(rows, schema=_schema())
    return pd.DataFrame(table.to_pandas())
