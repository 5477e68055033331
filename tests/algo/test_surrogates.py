import numpy as np
import pytest

from repro.algo.surrogates import Surrogate
from repro.algo.teachers import Exact
from repro.behavior import Behavior


def behavior(x_middle, max_y=0.0, steps=5):
    xy = np.zeros((steps, 2))
    xy[steps // 2, 0] = x_middle
    xy[-1, 1] = max_y
    return Behavior(sensors=np.zeros((steps, 11)), xy=xy, middle_step=steps // 2)


def prefers_first(strategy, a, b):
    """What the client does with a pair: the surrogate's margin, answered by an exact teacher."""
    return Exact().answer(Surrogate(strategy).margin(a, b), None)


def test_rightmost_and_leftmost():
    left, right = behavior(-1.0), behavior(2.0)
    assert prefers_first("rightmost", right, left)
    assert not prefers_first("rightmost", left, right)
    assert prefers_first("leftmost", left, right)
    assert not prefers_first("leftmost", right, left)


def test_only_the_middle_step_counts():
    a = behavior(1.0)
    xy = a.xy.copy()
    xy[-1, 0] = 100.0  # far right at the end, not at the middle
    b = Behavior(sensors=a.sensors, xy=xy, middle_step=a.middle_step)
    c = behavior(1.5)
    assert prefers_first("rightmost", c, b)


@pytest.mark.parametrize("strategy", ["rightmost", "leftmost"])
def test_ties_go_to_the_first(strategy):
    a, b = behavior(0.5), behavior(0.5)
    assert prefers_first(strategy, a, b) and prefers_first(strategy, b, a)


def test_stop_rule():
    surrogate = Surrogate("rightmost")
    assert surrogate.stops(behavior(0.0, max_y=3.0), barrier_y=3.0)  # y >= Yb at some step
    assert not surrogate.stops(behavior(0.0, max_y=2.99), barrier_y=3.0)


def test_unknown_strategy():
    with pytest.raises(ValueError, match="unknown surrogate strategy"):
        Surrogate("upmost")
