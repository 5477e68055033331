"""repro.layout formats and parses every place: a run's place names that run, and only it."""

import pytest
from command_line import naming
from hypothesis import given
from hypothesis import strategies as st

from repro import layout
from repro.errors import StoreError
from repro.experiment import CONDITIONS, MAX_RUNS, Cell, Run

CELLS = st.builds(Cell, st.from_regex(r"[a-z][a-z0-9_]{0,11}", fullmatch=True),
                  st.sampled_from([0.5, 7.5, 15.0, 60.0, 240.0, 1800.0]))
RUNS = st.builds(Run, CELLS, st.sampled_from(CONDITIONS), st.integers(0, MAX_RUNS - 1))


@given(RUNS)
def test_a_runs_place_names_that_run_and_its_result_lies_under_its_results_root(run):
    place = layout.run_dir("runs", run)
    assert layout.run_named(place) == run
    assert layout.index_of(place) == run.index
    file = layout.result_file("results", run)
    assert file.name == place.name + ".parquet" and file.parent.parts[1:] == place.parent.parts[1:]
    assert layout.results_root(file).name == "results" and layout.index_of(file) == run.index
    assert layout.result_named(file) == run


@pytest.mark.parametrize("place", [
    "runs/paper/cadence=60/allied/seed=00017",     # not the canonical name of run 17
    "runs/paper/cadence=60.0/allied/seed=0017",    # nor of cadence 60
    "runs/paper/cadence=60/both/seed=0017",        # no such condition
    "runs/paper/every=60/allied/seed=0017",
    "runs/paper/cadence=60/allied/run=0017",
    "seed=0017",
])
def test_a_place_that_names_no_run_is_refused_naming_it(place):
    with pytest.raises(StoreError, match=naming(place)):
        layout.run_named(place)


def test_a_result_is_named_by_its_run_and_its_suffix():
    for place in ("results/paper/cadence=60/allied/seed=0017.csv",
                  "results/paper/cadence=60/allied/seed=017.parquet"):
        with pytest.raises(StoreError, match=naming(place)):
            layout.result_named(place)


def test_listings_are_by_condition_then_index_and_skip_what_is_not_a_run(tmp_path):
    runs = [Run(Cell("p", 60.0), c, i) for c in reversed(CONDITIONS) for i in (12, 3)]
    for run in runs:
        layout.run_dir(tmp_path, run).mkdir(parents=True)
        layout.result_file(tmp_path, run).write_bytes(b"")
    base = layout.cadence_dir(tmp_path, Cell("p", 60.0))
    (base / "single" / ".tmp-seed=0004-killed").mkdir()
    (base / "single" / "seed=7").mkdir()
    (base / "single" / "seed=0005.parquet.tmp").write_bytes(b"")
    ordered = sorted(runs, key=lambda r: (CONDITIONS.index(r.condition), r.index))
    assert layout.run_dirs(tmp_path, Cell("p", 60.0)) == [
        layout.run_dir(tmp_path, r) for r in ordered]
    assert layout.result_files(tmp_path, Cell("p", 60.0)) == [
        layout.result_file(tmp_path, r) for r in ordered]
    (base / "allied" / "seed=0001.parquet").mkdir()
    with pytest.raises(StoreError, match=naming(base / "allied" / "seed=0001.parquet")):
        layout.result_files(tmp_path, Cell("p", 60.0))


def test_cadences_are_read_from_canonical_directory_names_only(tmp_path):
    for s in (60.0, 7.5, 240.0):
        layout.cadence_dir(tmp_path, Cell("p", s)).mkdir(parents=True)
    assert layout.cadences(tmp_path, profile="p") == [7.5, 60.0, 240.0]
    (tmp_path / "p" / "cadence=60.0").mkdir()
    with pytest.raises(StoreError, match=naming(tmp_path / "p" / "cadence=60.0")):
        layout.cadences(tmp_path, profile="p")
