"""What a user model sees (models.features): each set's values, widths and determinism."""

import dataclasses

import numpy as np
import pytest
from command_line import exit_code
from preference_tables import ordered_table
from testdata import QUICK

from benchmarks.reference_training import trained_plainly
from repro.algo import features
from repro.algo.models import predict, train_model
from repro.behavior import FEATURES, Behavior
from repro.config import ConfigError, load_profile
from repro.events.costs import network_scale
from repro.experiment import Run

PAPER = load_profile()


def behavior(steps=40, middle=20, seed=0):
    rng = np.random.default_rng(seed)
    return Behavior(sensors=rng.uniform(size=(steps, 11)), xy=rng.normal(size=(steps, 2)),
                    middle_step=middle)


def models(name, k=4):
    return dataclasses.replace(PAPER.models, features=name, feature_steps=k)


def test_each_set_reads_the_evaluation_at_its_steps():
    b = behavior()
    assert np.array_equal(features.of(b, models("paper")), b.sensors[20, FEATURES])
    assert np.array_equal(features.of(b, models("pose")), b.xy[20])
    assert features.steps(models("pose_series"), 20).tolist() == [5, 10, 15, 20]
    assert np.array_equal(features.of(b, models("pose_series")), b.xy[[5, 10, 15, 20]].ravel())
    series = features.of(b, models("sensors_series", k=2))
    assert np.array_equal(series, np.concatenate([b.sensors[10, FEATURES],
                                                  b.sensors[20, FEATURES]]))


@pytest.mark.parametrize("name, k, width", [("paper", 4, 6), ("pose", 4, 2),
                                            ("sensors_series", 4, 24), ("pose_series", 3, 6)])
def test_the_width_is_what_of_returns(name, k, width):
    assert features.width(models(name, k)) == width == features.of(behavior(), models(name, k)).size


def test_the_default_leaves_every_stored_config_as_it_was():
    assert "features" not in PAPER.to_json() and "feature_steps" not in PAPER.to_json()
    assert network_scale(PAPER.models) == 1.0
    pose = PAPER.replace(**{"models.features": "pose"})
    assert '"features":"pose"' in pose.to_json() and pose.sha256() != PAPER.sha256()
    assert network_scale(pose.models) == (12 * 5 + 13) / (12 * 13 + 13)


def test_a_series_longer_than_half_the_run_is_refused():
    with pytest.raises(ConfigError, match="feature_steps must be at most physics.middle_step"):
        PAPER.replace(**{"models.features": "pose_series", "models.feature_steps": 8,
                         "physics.middle_step": 6})
    with pytest.raises(ConfigError, match="features"):
        PAPER.replace(**{"models.features": "sight"})


@pytest.mark.parametrize("width", [2, 8, 24])
@pytest.mark.parametrize("arithmetic", ["portable", "libm"])
def test_the_compiled_loop_is_its_plain_reference_bitwise_at_every_width(width, arithmetic):
    config = dataclasses.replace(
        PAPER.models, arithmetic=arithmetic, sweep_factor=20.0,
        features={2: "pose", 8: "pose_series", 24: "sensors_series"}[width])
    f6, p = ordered_table(7, seed=width)
    f = np.random.default_rng(width).uniform(size=(7, width))
    f[:, 0] = f6[:, 0]  # the order the table holds
    made = [train_model(tables=[(f, p)], config=config, rng=np.random.default_rng(3))]
    with trained_plainly():
        made.append(train_model(tables=[(f, p)], config=config, rng=np.random.default_rng(3)))
    assert made[0].params.w1.shape == (12, 2 * width + 1)
    assert made[0].params.w1.tobytes() == made[1].params.w1.tobytes()
    assert made[0].params.w2.tobytes() == made[1].params.w2.tobytes()
    assert (made[0].sweeps, made[0].success) == (made[1].sweeps, made[1].success)
    pairs = np.concatenate([f[:, None].repeat(7, 1), f[None].repeat(7, 0)], axis=2)
    assert predict(made[0].params, pairs).shape == (7, 7)


def _files(root):
    return {p.relative_to(root).as_posix().split("/", 1)[1]: p.read_bytes()
            for p in sorted(root.rglob("*.parquet"))}


@pytest.mark.parametrize("name", ["pose", "sensors_series"])
@pytest.mark.slow
def test_a_run_with_wider_or_narrower_models_is_the_same_bytes_with_1_or_2_jobs(tmp_path, name):
    made = {}
    for jobs in ("1", "2"):
        assert exit_code(["run", "--profile", str(QUICK), "--condition", "allied", "--seed", "1",
                          "--set", f"name=quick_{name},models.features={name}", "--jobs", jobs,
                          "--root", str(tmp_path / jobs)]) == 0
        made[jobs] = _files(tmp_path / jobs)
    assert made["1"] and made["1"] == made["2"]
    config = load_profile(QUICK).replace(**{"name": f"quick_{name}", "models.features": name})
    path = Run.of(config, "allied", 1).place(tmp_path / "1")
    assert exit_code(["replay", str(path), "--jobs", "1"]) == 0
