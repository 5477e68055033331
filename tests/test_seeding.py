import numpy as np
import pytest

from repro.seeding import run_seed, streams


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
