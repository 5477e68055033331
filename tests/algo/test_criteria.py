"""A user as an interface (repro.algo.surrogates.Criterion): a new kind of user made here, in
the tests alone (one class and its registry entry), runs through the client, the oracle
scores, the diagnostics and a whole run."""

import numpy as np
import pytest

from repro import experiment
from repro.algo import diagnostics, score, surrogates
from repro.algo.surrogates import Criterion, Surrogate
from repro.algo.teachers import Exact
from repro.behavior import Behavior
from repro.events import simulate
from repro.experiment import Run


class HighestY(Criterion):
    """A user who prefers the body's highest y at T/2."""

    def margin(self, a: Behavior, b: Behavior) -> float:
        return float(a.xy[a.middle_step, 1] - b.xy[b.middle_step, 1])


@pytest.fixture
def highest_y(monkeypatch):
    """The new user in the criteria's registry, the single condition's user."""
    monkeypatch.setitem(surrogates.CRITERIA, "highest_y", HighestY())
    monkeypatch.setitem(experiment.USERS, "single", ("highest_y",))
    return "highest_y"


def _at(x: float, y: float) -> Behavior:
    xy = np.zeros((4, 2))
    xy[2] = (x, y)
    return Behavior(sensors=np.zeros((4, 11)), xy=xy, middle_step=2)


def test_the_new_user_answers_by_y_where_a_rightmost_one_answers_by_x(highest_y):
    high_left, low_right = _at(-1.0, 2.0), _at(1.0, 0.5)
    user, rightmost = Surrogate(highest_y), Surrogate("rightmost")
    assert Exact().answer(user.margin(high_left, low_right), None) is True
    assert Exact().answer(rightmost.margin(high_left, low_right), None) is False


def test_the_oracle_and_the_diagnostics_read_the_new_users_margins(highest_y):
    behaviors = [_at(0.0, 1.0), _at(5.0, 3.0), _at(-2.0, 2.0)]
    margins = HighestY().margins(behaviors)
    np.testing.assert_array_equal(score.oracle_scores(margins), [0.5 / 3, 2.5 / 3, 1.5 / 3])
    perfect = 1.0 / (1.0 + np.exp(-margins))  # a model that orders pairs by y
    assert diagnostics.pair_agreement(perfect, margins) == 1.0
    assert diagnostics.pair_agreement(perfect.T, margins) == 0.0


def test_a_whole_run_answers_by_the_new_users_criterion(highest_y, quick_config):
    seen: dict[int, Behavior] = {}
    tables, _, _ = simulate(quick_config, Run.of(quick_config, "single", 0),
                            observe=lambda server: seen.update(
                                (cid, b) for cid, (b, _) in server.evaluated.items()))
    rows = tables["preferences"].to_pylist()
    judged = [r for r in rows if {r["new_id"], r["against_id"]} <= set(seen)]
    assert judged
    for r in judged:
        loser = r["against_id"] if r["winner_id"] == r["new_id"] else r["new_id"]
        assert HighestY().margin(seen[r["winner_id"]], seen[loser]) >= 0.0
