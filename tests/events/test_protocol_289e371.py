"""The original's model protocol as of commit 289e371 (profile code_289e371), as switches: the
collective model built once every user has one, the answering user's table first, and each
network's weights drawn from the virtual second it is made in."""

import copy

import numpy as np
import pytest
from testdata import QUICK_CODE

from repro import seeding
from repro.algo import models
from repro.config import ConfigError, load_profile
from repro.events import simulate
from repro.events.run import _clock_rng
from repro.experiment import Run

FEBRUARY = {"models.validation": "none", "models.collective": "all_ready",
            "models.init_seed": "clock_second"}


def _trainings(monkeypatch, config, condition="allied", index=1):
    """Run once; return each training as (its generator's first draws, its tables) and logs."""
    seen = []
    real = models.train_model

    def recorded(*, tables, config, rng, max_updates=None):
        seen.append((copy.deepcopy(rng).uniform(size=4), [f for f, _ in tables]))
        return real(tables=tables, config=config, rng=rng, max_updates=max_updates)

    monkeypatch.setattr(models, "train_model", recorded)
    tables, _, _ = simulate(config, Run.of(config, condition, index))
    return seen, tables["models"].to_pydict()


def test_the_289e371_profile_is_the_code_profile_with_the_februarys_models():
    code, february = load_profile("code"), load_profile("code_289e371")
    for key, value in {**FEBRUARY, "models.sweep_rule": "code",
                       "models.sweep_factor": 1000.0}.items():
        section, name = key.split(".")
        assert getattr(getattr(february, section), name) == value, key
    assert (february.physics, february.fitness, february.evolution) == (
        code.physics, code.fitness, code.evolution)
    assert '"collective"' not in code.to_json() and '"init_seed"' not in code.to_json()


def test_the_collective_waits_for_every_user_and_starts_with_the_answering_one(monkeypatch):
    config = load_profile(QUICK_CODE).replace(**FEBRUARY)
    seen, logged = _trainings(monkeypatch, config)
    names = logged["model"]
    assert "coll" in names
    first_coll = names.index("coll")
    assert {"u0", "u1"} <= set(names[:first_coll])
    for k, name in enumerate(names):
        if name == "coll":  # right after the answering user's own training, her table first
            assert names[k - 1] in ("u0", "u1")
            assert np.array_equal(seen[k][1][0], seen[k - 1][1][0])
    always = config.replace(**{"models.collective": "always"})
    names_always = _trainings(monkeypatch, always)[1]["model"]
    assert names_always.index("coll") < names_always.index("u1")  # today's: on u0's table alone


def test_networks_made_in_the_same_virtual_second_start_alike():
    config = load_profile("code_289e371")
    seed = Run.of(config, "allied", 3).seed_sequence()
    made = _clock_rng(config, seed)
    draws = [made(us).uniform(size=5) for us in (7_000_000, 7_999_999, 8_000_000)]
    assert np.array_equal(draws[0], draws[1])
    assert not np.array_equal(draws[1], draws[2])
    assert np.array_equal(draws[2], seeding.clock_stream(seed, 8).uniform(size=5))
    assert _clock_rng(config.replace(**{"models.init_seed": "stream"}), seed) is None


def test_a_run_under_the_clock_seed_draws_each_network_from_its_second(monkeypatch):
    config = load_profile(QUICK_CODE).replace(**FEBRUARY)
    seen, logged = _trainings(monkeypatch, config)
    seed = Run.of(config, "allied", 1).seed_sequence()
    first = seen[0][0]  # the first training starts when its insertion completes
    second = int(round(logged["time_s"][0] * 1e6)) // 1_000_000
    assert np.array_equal(first, seeding.clock_stream(seed, second).uniform(size=4))
    stream = config.replace(**{"models.init_seed": "stream"})
    assert not np.array_equal(_trainings(monkeypatch, stream)[0][0][0], first)


@pytest.mark.parametrize("key", ["models.collective", "models.init_seed"])
def test_an_unknown_protocol_choice_names_its_key(key):
    with pytest.raises(ConfigError, match=key.split(".")[1]):
        load_profile("code").replace(**{key: "sometimes"})
