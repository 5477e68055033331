"""A saved run read back to be made again, and how the tables made again differ from it.

What ``repro replay`` and :func:`repro.replay` share: :func:`read` takes a run directory (every
table compared) or a saved result (``results/.../seed=NNNN.parquet``: its summary alone), and
:meth:`Saved.differences` says, table by table, how a run made again from its recorded config
and seed differs. A summary saved before some of its columns existed is compared without them
(:func:`repro.summary.like`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import pyarrow as pa

from repro import difference, results_tree, store, summary
from repro.config import Config
from repro.experiment import Run
from repro.provenance import checked, recorded


@dataclass(frozen=True)
class Saved:
    """A run as saved: its tables, what made it, and the config and run to make it again.

    Attributes:
        path: its run directory or result file.
        tables: every table of a run directory, or a result's ``summary`` alone.
        provenance: what made it (a live run's has ``users``).
        config: the config it ran with.
        run: its key (condition and index).
    """

    path: Path
    tables: dict[str, pa.Table]
    provenance: dict[str, str]
    config: Config
    run: Run

    @property
    def is_result(self) -> bool:
        """A saved result: its summary alone is compared."""
        return self.path.is_file()

    @property
    def row(self) -> dict:
        """Its summary's one row."""
        return self.tables["summary"].to_pylist()[0]

    def differences(self, made: Mapping[str, pa.Table]) -> dict[str, str]:
        """By table, a line on how ``made`` (the tables made again) differs: {} if identical."""
        if self.is_result:
            line = results_tree.compared(self.row, made["summary"])
            return {"summary": line} if line else {}
        made = {**made, "summary": summary.like(made["summary"], self.row)}
        return {name: line for name in sorted({*made, *self.tables})
                if (line := difference.describe(name, self.tables.get(name), made.get(name)))}


def read(path: str | Path) -> Saved:
    """A run directory or a saved result, every file checked, to be made again.

    Raises:
        StoreError: it is neither, or is corrupt or foreign.
    """
    path = Path(path)
    if path.is_file():
        row, provenance = results_tree.read_result(path)
        config, run = checked(provenance, row, path)
        return Saved(path, {"summary": pa.Table.from_pylist([row])}, provenance, config, run)
    tables = {**store.read_run(path), **store.read_extras(path)}
    provenance, config, run = recorded(path)
    return Saved(path, tables, provenance, config, run)
