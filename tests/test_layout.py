"""repro.layout lists a tree: a cell's runs and results in the tables' order, its cadences."""

import pytest
from command_line import naming

from repro import layout
from repro.errors import StoreError
from repro.experiment import CONDITIONS, Cell, Run


def test_listings_are_by_condition_then_index_and_skip_what_is_not_a_run(tmp_path):
    runs = [Run(Cell("p", 60.0), c, i) for c in reversed(CONDITIONS) for i in (12, 3)]
    for run in runs:
        run.place(tmp_path).mkdir(parents=True)
        run.result_file(tmp_path).write_bytes(b"")
    base = Cell("p", 60.0).place(tmp_path)
    (base / "single" / ".tmp-seed=0004-killed").mkdir()
    (base / "single" / "seed=7").mkdir()
    (base / "single" / "seed=0005.parquet.tmp").write_bytes(b"")
    ordered = [Run(Cell("p", 60.0), c, i) for c in CONDITIONS for i in (3, 12)]
    assert layout.run_dirs(tmp_path, Cell("p", 60.0)) == [
        r.place(tmp_path) for r in ordered]
    assert layout.result_files(tmp_path, Cell("p", 60.0)) == [
        r.result_file(tmp_path) for r in ordered]
    (base / "allied" / "seed=0001.parquet").mkdir()
    with pytest.raises(StoreError, match=naming(base / "allied" / "seed=0001.parquet")):
        layout.result_files(tmp_path, Cell("p", 60.0))


def test_cadences_are_read_from_canonical_directory_names_only(tmp_path):
    for s in (60.0, 7.5, 240.0):
        Cell("p", s).place(tmp_path).mkdir(parents=True)
    assert layout.cadences(tmp_path, profile="p") == [7.5, 60.0, 240.0]
    (tmp_path / "p" / "cadence=60.0").mkdir()
    with pytest.raises(StoreError, match=naming(tmp_path / "p" / "cadence=60.0")):
        layout.cadences(tmp_path, profile="p")
