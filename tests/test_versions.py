"""A versioned table (repro.versions): the summary grown by one column in a test, the committed
summaries read through its migration, unchanged on disk."""

from pathlib import Path

import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq
import pytest

from repro import store, summary
from repro.versions import Column, Versions, unknown

RESULTS = Path(__file__).resolve().parents[1] / "results"
FIRST = RESULTS / "constant/cadence=60/single/seed=0005.parquet"  # made before version 2
SECOND = RESULTS / "graded_oracle/cadence=60/single/seed=0005.parquet"


def _per_generation(table: pa.Table, schema: pa.Schema) -> pa.Table:
    """A migration that computes its column from the ones before it."""
    ratio = pc.divide(pc.cast(table["evaluations"], pa.float64()), table["generations"])
    return table.append_column(schema.field("evaluations_per_generation"), ratio)


GROWN = Versions(  # the package's summary and one column more: one line and its migration
    (*summary.COLUMNS, Column("evaluations_per_generation", pa.float64(), since=3)),
    {**summary.MIGRATIONS, 3: _per_generation})
UNKNOWN = Versions((*summary.COLUMNS, Column("peak_y", pa.float64(), since=3)),
                   {**summary.MIGRATIONS, 3: unknown})


def _read(file: Path) -> pa.Table:
    return pq.read_table(file).replace_schema_metadata(None)


def test_the_committed_summaries_are_each_in_one_of_the_declared_versions():
    assert [summary.VERSIONS.stored_version(pq.read_schema(f)) for f in (FIRST, SECOND)] == [1, 2]
    assert summary.VERSIONS.stored_version(pa.schema([("profile", pa.string())])) is None


@pytest.mark.parametrize("file", [FIRST, SECOND])
def test_a_column_added_in_a_test_reads_every_committed_version_through_the_migrations(file):
    stored = file.read_bytes()
    table = _read(file)
    version = GROWN.stored_version(table.schema)
    grown = GROWN.migrate(table, version).to_pylist()[0]
    now = store.summary_file(file)[0]  # the package reads it as it did
    assert grown == {**now, "evaluations_per_generation": now["evaluations"] / now["generations"]}
    assert GROWN.version_of(grown) == (3 if version == 2 else 1)
    unknown_row = UNKNOWN.migrate(table, version).to_pylist()[0]
    assert unknown_row["peak_y"] is None and UNKNOWN.version_of(unknown_row) == version
    assert file.read_bytes() == stored


def test_a_new_summary_is_taken_to_a_stored_rows_version_to_be_compared():
    new = UNKNOWN.migrate(_read(SECOND), 2).set_column(
        len(summary.COLUMNS), "peak_y", pa.array([3.5]))
    assert UNKNOWN.version_of(new.to_pylist()[0]) == 3
    first = UNKNOWN.migrate(_read(FIRST), 1).to_pylist()[0]
    like = UNKNOWN.like(new, first).to_pylist()[0]
    assert [like[n] for n in UNKNOWN.added(1)] == [None] * 4
    assert UNKNOWN.like(new, new.to_pylist()[0]) is new


def test_a_version_without_its_migration_or_a_column_a_run_fills_is_refused():
    with pytest.raises(ValueError, match=r"versions \[2, 3\] need one migration each"):
        Versions(GROWN.columns, summary.MIGRATIONS)
    with pytest.raises(ValueError, match="version 3 adds no column a run always fills"):
        Versions((*summary.COLUMNS, Column("maybe", pa.float64(), since=3, nullable=True)),
                 {**summary.MIGRATIONS, 3: unknown})
