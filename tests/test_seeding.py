import numpy as np
import pytest

from repro.experiment import Cell, Run
from repro.seeding import streams


def run_seed(*, profile, condition, cadence_s, index):
    return Run(Cell(profile, cadence_s), condition, index).seed_sequence()


def _draws(seed):
    return {name: rng.random(4) for name, rng in streams(seed).items()}


def test_a_run_seed_rebuilds_alone_and_streams_are_stable():
    a = run_seed(profile="paper", condition="allied", cadence_s=60.0, index=17)
    b = run_seed(profile="paper", condition="allied", cadence_s=60.0, index=17)
    first, again, rebuilt = _draws(a), _draws(a), _draws(b)
    for name in first:
        assert np.array_equal(first[name], again[name])
        assert np.array_equal(first[name], rebuilt[name])
    assert not np.array_equal(first["evolution"], first["models"])


@pytest.mark.parametrize("change", [
    {"profile": "code"}, {"condition": "single"}, {"cadence_s": 30.0}, {"index": 18}])
def test_each_part_of_the_key_changes_the_streams(change):
    key = dict(profile="paper", condition="allied", cadence_s=60.0, index=17)
    base = _draws(run_seed(**key))
    other = _draws(run_seed(**{**key, **change}))
    assert not np.array_equal(base["evolution"], other["evolution"])


def test_bad_keys_are_errors():
    with pytest.raises(ValueError, match="unknown condition"):
        run_seed(profile="paper", condition="solo", cadence_s=60.0, index=0)
    with pytest.raises(ValueError, match="run index"):
        run_seed(profile="paper", condition="single", cadence_s=60.0, index=-1)


def test_a_run_is_one_value_with_its_seed_and_path(tmp_path):
    from repro.experiment import Run

    run = Run(Cell("paper", 60), "allied", 17)
    assert run.cadence_s == 60.0 and isinstance(run.cadence_s, float)
    assert run == Run(Cell("paper", 60.0), "allied", np.int64(17))
    seed = run_seed(profile="paper", condition="allied", cadence_s=60.0, index=17)
    assert run.seed_sequence().entropy == seed.entropy
    assert run.entropy() == ",".join(str(w) for w in seed.entropy)
    assert run.place(tmp_path) == (tmp_path / "paper" / "cadence=60" / "allied"
                                             / "seed=0017")
    assert Run(Cell("p", 7.5), "single", 12345).place("r").parts == (
        "r", "p", "cadence=7.5", "single", "seed=12345")


@pytest.mark.parametrize("key, message", [
    (("../x", 60.0, "single", 0), "profile name"),
    (("", 60.0, "single", 0), "profile name"),
    (("paper", float("inf"), "single", 0), "cadence"),
    (("paper", float("nan"), "single", 0), "cadence"),
    (("paper", 1e300, "single", 0), "cadence"),
    (("paper", 0.0, "single", 0), "cadence"),
    (("paper", 60.0, "duo", 0), "unknown condition"),
    (("paper", 60.0, "single", 10**20), "run index"),
    (("paper", 60.0, "single", 1.0), "run index"),
    (("paper", 60.0, "single", True), "run index"),
])
def test_a_bad_run_is_refused_when_made(key, message):
    from repro.experiment import Run, RunError

    with pytest.raises(RunError, match=message):
        Run(Cell(*key[:2]), *key[2:])


def test_a_cell_gives_its_runs_config_and_holds_the_cadence_once():
    from repro.config import load_profile
    from repro.experiment import RunError

    config = load_profile("paper")
    cell = Cell.of(config)
    assert (cell.profile, cell.cadence_s) == ("paper", config.clients.cadence_s)
    assert cell.config(config) is config
    faster = Cell("paper", 15).config(config)
    assert faster.clients.cadence_s == 15.0 and faster.name == "paper"
    assert Run(Cell("paper", 15), "single", 0).config(config) == faster
    run = Run.of(faster, "allied", 3)
    assert (run.cell, run.profile, run.cadence_s) == (Cell("paper", 15.0), "paper", 15.0)
    with pytest.raises(RunError, match="given config 'paper'"):
        Cell("code", 60).config(config)
    with pytest.raises(RunError, match="a Cell"):
        Run("paper", "single", 0)
