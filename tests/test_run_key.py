"""A Run is the one record of a run: its place and the run a place names, its sort order, the
run a summary row or a provenance names; a path that is not a run's is one StoreError."""

import pytest
from command_line import naming
from hypothesis import given
from hypothesis import strategies as st

from repro import layout
from repro.errors import ReproException, StoreError
from repro.experiment import CONDITIONS, MAX_RUNS, Cell, Run, RunError

CELLS = st.builds(Cell, st.from_regex(r"[a-z][a-z0-9_]{0,11}", fullmatch=True),
                  st.sampled_from([0.5, 7.5, 15.0, 60.0, 240.0, 1800.0]))
RUNS = st.builds(Run, CELLS, st.sampled_from(CONDITIONS), st.integers(0, MAX_RUNS - 1))


def test_a_runs_place_is_spelled_once():
    run = Run(Cell("paper", 60.0), "allied", 17)
    assert run.name == "seed=0017"
    assert run.place("runs").as_posix() == "runs/paper/cadence=60/allied/seed=0017"
    assert run.result_file("results").as_posix() == \
        "results/paper/cadence=60/allied/seed=0017.parquet"
    assert Run(Cell("p", 7.5), "single", 123456).place("r").as_posix() == \
        "r/p/cadence=7.5/single/seed=123456"


@given(RUNS)
def test_a_runs_place_names_that_run_and_its_result_lies_under_its_results_root(run):
    place = run.place("runs")
    assert Run.at(place) == run
    assert layout.index_of(place) == run.index
    file = run.result_file("results")
    assert file.name == place.name + ".parquet" and file.parent.parts[1:] == place.parent.parts[1:]
    assert layout.results_root(file).name == "results" and layout.index_of(file) == run.index
    assert Run.saved_at(file) == run


@given(st.lists(RUNS, max_size=12))
def test_runs_sort_by_condition_in_paper_order_then_index(runs):
    ordered = sorted(runs, key=lambda r: r.order)
    assert [(CONDITIONS.index(r.condition), r.index) for r in ordered] == sorted(
        (CONDITIONS.index(r.condition), r.index) for r in runs)


def test_the_sort_order_is_the_papers_not_the_alphabets():
    runs = [Run(Cell("p", 60.0), c, i) for c in ("opposing", "allied", "single") for i in (2, 1)]
    assert [(r.condition, r.index) for r in sorted(runs, key=lambda r: r.order)] == [
        ("single", 1), ("single", 2), ("allied", 1), ("allied", 2), ("opposing", 1),
        ("opposing", 2)]


@given(RUNS)
def test_a_summary_row_and_a_provenance_name_their_run(run):
    row = {"profile": run.profile, "cadence_s": run.cadence_s, "condition": run.condition,
           "index": run.index, "success": False}
    assert Run.of_row(row) == run and run.summarised_in(row)
    assert not run.summarised_in({**row, "index": (run.index + 1) % MAX_RUNS})
    assert run.named_in({"condition": run.condition, "index": str(run.index)})
    assert not run.named_in({"condition": run.condition, "index": f"{run.index:04d}x"})


def test_a_row_that_names_no_run_is_refused():
    with pytest.raises(RunError, match="unknown condition 'both'"):
        Run.of_row({"profile": "p", "cadence_s": 60.0, "condition": "both", "index": 0})


@pytest.mark.parametrize("place", [
    "runs/paper/cadence=60/allied/seed=00017",     # not the canonical name of run 17
    "runs/paper/cadence=60.0/allied/seed=0017",    # nor of cadence 60
    "runs/paper/cadence=60/both/seed=0017",        # no such condition
    "runs/paper/every=60/allied/seed=0017",
    "runs/paper/cadence=60/allied/run=0017",
    "runs/Paper!/cadence=60/allied/seed=0017",     # no such profile name
    "seed=0017",
])
def test_a_place_that_names_no_run_is_refused_naming_it(place):
    with pytest.raises(StoreError, match=naming(place)) as refused:
        Run.at(place)
    assert isinstance(refused.value, ReproException) and "\n" not in str(refused.value)


def test_a_result_is_named_by_its_run_and_its_suffix():
    for place in ("results/paper/cadence=60/allied/seed=0017.csv",
                  "results/paper/cadence=60/allied/seed=017.parquet"):
        with pytest.raises(StoreError, match=naming(place)):
            Run.saved_at(place)
