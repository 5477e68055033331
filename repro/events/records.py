"""The run's logs, gathered as typed Arrow tables (its summary's schema: :mod:`repro.experiment`).

``endings`` is kept only with ``run.log_endings``: a row per controller that had ended its
evaluation past the barrier line and left the population in a generation step, with the
dominator nearest to it (the least fit of those that dominated it; none when the whole
population was non-dominated and it was the least fit survivor, replaced by the random genome).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import pyarrow as pa

SCHEMAS = {
    "generations": pa.schema([
        ("generation", pa.int64()), ("time_s", pa.float64()), ("best_id", pa.int64()),
        ("best_fu", pa.float64()), ("best_sigma", pa.float64()),
        ("best_fitness", pa.float64()), ("best_age", pa.int64()), ("best_max_y", pa.float64()),
        ("rule", pa.string()), ("above_barrier", pa.int64()), ("ended_above", pa.int64()),
        ("front_size", pa.int64()), ("evaluations", pa.int64()),
        ("spearman_sigma_x", pa.float64()), ("agree_u0", pa.float64()),
        ("agree_u1", pa.float64()), ("agree_coll", pa.float64()),
        ("best_weights", pa.list_(pa.float64())),
    ]),
    "preferences": pa.schema([
        ("time_s", pa.float64()), ("user", pa.int64()), ("new_id", pa.int64()),
        ("against_id", pa.int64()), ("winner_id", pa.int64()), ("inferred", pa.int64()),
        ("new_x_middle", pa.float64()), ("new_max_y", pa.float64()),
        ("against_x_middle", pa.float64()), ("against_max_y", pa.float64()),
    ]),
    "endings": pa.schema([
        ("generation", pa.int64()), ("holder_id", pa.int64()), ("holder_fu", pa.float64()),
        ("holder_sigma", pa.float64()), ("holder_age", pa.int64()),
        ("dominators", pa.int64()), ("dominators_ended", pa.int64()),
        ("nearest_id", pa.int64()), ("nearest_fu", pa.float64()),
        ("nearest_sigma", pa.float64()), ("nearest_age", pa.int64()),
        ("nearest_ended", pa.bool_()), ("holders_kept", pa.int64()),
    ]),
    "models": pa.schema([
        ("time_s", pa.float64()), ("model", pa.string()), ("controllers", pa.int64()),
        ("entries", pa.int64()), ("sweeps", pa.int64()), ("updates", pa.int64()),
        ("checks", pa.int64()), ("success", pa.bool_()), ("error", pa.float64()),
    ]),
}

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
