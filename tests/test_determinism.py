"""make determinism: whole runs with --jobs 1, 2 and 3 beside a busy core, and their replays."""

import shutil

import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from testdata import QUICK

from benchmarks import determinism


@pytest.mark.slow
def test_every_condition_is_the_same_bytes_with_any_jobs_beside_a_busy_core(capsys):
    assert determinism.main(["--profile", str(QUICK), "--seeds", "3"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[-1] == ("3 of 3 runs identical across --jobs 1,2,3 and their replays, a busy core "
                       "beside them")


def test_a_copy_that_differs_is_named_with_what_differs(tmp_path):
    made = tmp_path / "made"
    assert determinism._repro("run", "--profile", str(QUICK), "--condition", "single", "--seed",
                              "0", "--jobs", "1", "--root", str(made)).returncode == 0
    run = next(made.glob("*/*/single/seed=0000"))
    copy = tmp_path / "copy"
    shutil.copytree(run, copy)
    assert determinism.differences(run, copy) == []
    table = pq.read_table(copy / "preferences.parquet")
    rows = table.to_pylist()
    rows[1]["new_x_middle"] += 1.0
    pq.write_table(pa.Table.from_pylist(rows, schema=table.schema), copy / "preferences.parquet")
    (copy / "models.parquet").unlink()
    lines = determinism.differences(run, copy)
    assert lines[0].startswith("models.parquet: missing in")
    assert lines[1].startswith(f"preferences: 1 of {table.num_rows} rows differ (first: row 1), "
                               f"in new_x_middle; largest difference 1")
