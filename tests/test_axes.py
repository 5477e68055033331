"""A sweep's axes (repro.axes): a new axis, made here in the tests alone (one Axis in AXES),
gives each point a profile of its own and is what `repro sweep` takes."""

import pytest
from command_line import exit_code
from testdata import QUICK

from repro import axes
from repro.axes import AXES, Axis, AxisError
from repro.config import load_profile

STEPS = Axis("feature_steps", "models.feature_steps", "steps of a series the models see",
             log=False, needs=("models.features", ("sensors_series", "pose_series")))


@pytest.fixture
def steps_axis(monkeypatch):
    monkeypatch.setitem(AXES, STEPS.name, STEPS)
    monkeypatch.setattr(axes, "INTEGER_KEYS", axes.INTEGER_KEYS | {STEPS.key})
    return STEPS.name


def test_a_new_axis_makes_each_point_a_profile_of_its_own(steps_axis):
    base = load_profile(QUICK).replace(**{"models.features": "pose_series"})
    point = AXES[steps_axis].point(base, 3.0)
    assert (point.name, point.models.feature_steps) == ("quick-feature_steps-3", 3)
    assert AXES[steps_axis].point(base, 4.0) == base  # the base's own value: the base itself
    with pytest.raises(AxisError, match="needs models.features = sensors_series or"):
        AXES[steps_axis].point(load_profile(QUICK), 3.0)


def test_repro_sweep_takes_the_new_axis(steps_axis, tmp_path, capsys):
    argv = ["sweep", steps_axis, "--values", "2,3", "--profile", str(QUICK), "--runs", "1",
            "--workers", "1", "--set", "models.features=pose_series,name=qpose",
            "--root", str(tmp_path), "--dry-run"]
    assert exit_code(argv) == 0
    out = capsys.readouterr().out
    assert "qpose-feature_steps-2" in out and "qpose-feature_steps-3" in out
    assert not any(tmp_path.iterdir())
