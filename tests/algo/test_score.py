import numpy as np
import pytest

from repro.algo.models import init_params, predict, train_model
from repro.algo.score import coordinate, model_scores
from repro.config import load_profile


def test_model_scores_is_the_mean_over_pairs_with_j_first():
    rng = np.random.default_rng(0)
    params = init_params(hidden=12, inputs=12, init_range=1.0, rng=rng)
    features = rng.uniform(size=(30, 6))
    expected = [np.mean([predict(params, np.concatenate([features[j], features[i]]))
                         for i in range(30)]) for j in range(30)]
    np.testing.assert_allclose(model_scores(params, features), expected, rtol=1e-12)


def test_a_liked_controller_scores_high():
    rng = np.random.default_rng(1)
    features = rng.uniform(size=(6, 6))
    v = features[:, 0]  # the user prefers a larger feature 0
    p = np.sign(v[:, None] - v[None, :]).astype(np.int8)
    result = train_model(tables=[(features, p)], config=load_profile().models, rng=rng)
    assert result.success
    sigma = model_scores(result.params, features)
    assert np.argmax(sigma) == np.argmax(v) and np.argmin(sigma) == np.argmin(v)


def test_model_scores_bad_features():
    params = init_params(hidden=3, inputs=12, init_range=1.0, rng=np.random.default_rng(0))
    with pytest.raises(ValueError, match="N x 6"):
        model_scores(params, np.zeros((4, 5)))
    with pytest.raises(ValueError, match="NaN"):
        model_scores(params, np.full((4, 6), np.nan))


A = np.array([0.2, 0.9, 0.5])
B = np.array([0.6, 0.1, 0.5])
C = np.array([0.3, 0.3, 0.3])


def rule(scores, errors):
    return coordinate(scores=scores, errors=errors, initial=0.5, size=3)


def test_start_is_initial_for_everyone():
    sigma, name = rule({"u0": None, "u1": None, "coll": None}, {})
    assert name == "none" and sigma.tolist() == [0.5] * 3


def test_rule_1_one_model():
    assert rule({"u0": A}, {"u0": 2.0})[1] == "u0"
    sigma, name = rule({"u0": None, "u1": B}, {"u1": 2.0})
    assert name == "u1" and sigma.tolist() == B.tolist()
    # the other user has no model yet: the collective is that one user's table, not used
    sigma, name = rule({"u0": A, "coll": C}, {"u0": 2.0, "coll": 1.0})
    assert name == "u0" and sigma.tolist() == A.tolist()


def test_rule_2_collective_when_strictly_better():
    sigma, name = rule({"u0": A, "u1": B, "coll": C}, {"u0": 2.0, "u1": 2.0, "coll": 1.0})
    assert name == "coll" and sigma.tolist() == C.tolist()


@pytest.mark.parametrize("coll_error", [10.0, 2.0])
def test_rule_3_max_of_the_individuals(coll_error):
    sigma, name = rule({"u0": A, "u1": B, "coll": C}, {"u0": 2.0, "u1": 2.0, "coll": coll_error})
    assert name == "indiv" and sigma.tolist() == [0.6, 0.9, 0.5]
    sigma, name = rule({"u0": A, "u1": B, "coll": C}, {"u0": 10.0, "u1": 2.0, "coll": 2.0})
    assert name == "indiv"  # eps_C < eps_0 but not < eps_1


def test_coordinate_errors():
    with pytest.raises(ValueError, match="unknown model"):
        rule({"user2": A}, {"user2": 1.0})  # u2 names the third user of a crowd
    with pytest.raises(ValueError, match="3 finite"):
        rule({"u0": np.ones(4)}, {"u0": 2.0})
    with pytest.raises(ValueError, match="no error"):
        rule({"u0": A}, {})
