"""The run's logs, gathered as they go and typed once (their schemas: :mod:`repro.experiment`)."""

from __future__ import annotations

from dataclasses import dataclass, field

import pyarrow as pa

from repro.experiment import SCHEMAS


@dataclass
class Recorder:
    """Rows of the three logs, appended as the run goes; :meth:`tables` types them once."""

    rows: dict[str, list[dict]] = field(default_factory=lambda: {name: [] for name in SCHEMAS})

    def add(self, table: str, **row: object) -> None:
        """Append one row to ``table``; its keys must be the table's columns."""
        columns = SCHEMAS[table].names
        if sorted(row) != sorted(columns):
            raise KeyError(f"{table} row has {sorted(row)}, expected {sorted(columns)}")
        self.rows[table].append(row)

    def tables(self) -> dict[str, pa.Table]:
        """Every log as an Arrow table with its fixed schema."""
        return {name: pa.Table.from_pylist(self.rows[name], schema=schema)
                for name, schema in SCHEMAS.items()}
