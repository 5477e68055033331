import dataclasses

import numpy as np
import pytest
from preference_tables import ordered_table, random_table

from benchmarks.reference_training import PLAIN, trained_plainly
from repro.algo import models
from repro.algo.models import LOOPS, ModelParams, predict, sweep_cap, train_model
from repro.config import load_profile

PAPER = dataclasses.replace(load_profile().models, arithmetic="libm")  # test_portable: "portable"


def train(tables, config=PAPER, seed=0, **kwargs):
    return train_model(tables=tables, config=config, rng=np.random.default_rng(seed), **kwargs)


def train_plainly(tables, **kwargs):
    """:func:`train` with the plain numpy reference in place of the compiled loop."""
    with trained_plainly():
        return train(tables, **kwargs)


def test_a_consistent_table_is_learned():
    features, p = ordered_table(6, seed=1)
    result = train([(features, p)])
    assert result.success and result.error == 2.0
    assert result.n_controllers == 6 and result.n_entries == 30
    assert result.updates == result.sweeps * 30 and result.checks == result.sweeps * 30
    assert 1 <= result.sweeps < result.cap == sweep_cap([6], PAPER)
    pairs = np.concatenate([features[:, None].repeat(6, 1), features[None].repeat(6, 0)], axis=2)
    q = predict(result.params, pairs)  # q[i, j]: i first
    off = ~np.eye(6, dtype=bool)
    assert (np.sign(q - 0.5)[off] == p[off]).all()  # the signs agree off the diagonal


def test_two_consistent_tables_give_error_1():
    result = train([ordered_table(4, seed=2), ordered_table(5, seed=3)])
    assert result.success and result.error == 1.0
    assert result.n_controllers == 9 and result.n_entries == 12 + 20


def test_contradicting_tables_fail_at_the_cap():
    features, p = ordered_table(3, seed=4)
    result = train([(features, p), (features, -p)])  # same pairs, opposite answers
    cap = 10_000 * ((9 + 9) / 2 - 6)
    assert not result.success and result.error == 10.0 and not result.truncated
    assert result.sweeps == result.cap == cap
    assert result.updates == cap * 12


def test_sweep_cap_formulas():
    assert sweep_cap([2], PAPER) == 1  # 10^4 (4/2 - 2) = 0: at least min_sweeps
    assert sweep_cap([3], PAPER) == 15_000
    assert sweep_cap([3, 3], PAPER) == 30_000
    assert sweep_cap([30], PAPER) == 10_000 * (450 - 30)
    code = dataclasses.replace(PAPER, sweep_rule="code", sweep_factor=1000.0)
    assert sweep_cap([3], code) == 3000
    assert sweep_cap([30, 30], code) == 1000 * 870
    assert sweep_cap([2], dataclasses.replace(PAPER, min_sweeps=7)) == 7


def test_two_controllers_one_sweep_and_update_counts():
    table = ordered_table(2, seed=5)
    result = train([table])
    assert result.sweeps == 1 and result.updates == 2 and result.checks == 2
    half = train([table], config=dataclasses.replace(PAPER, diagonal="half"))
    assert half.n_entries == 4 and half.updates == 4 and half.checks == 2


def test_small_tables_are_left_out():
    one = (np.zeros((1, 6)), np.zeros((1, 1), dtype=np.int8))
    result = train([ordered_table(3, seed=6), one])
    assert result.error == 2.0 and result.n_controllers == 3
    with pytest.raises(ValueError, match="nothing to train"):
        train([one])


def test_max_updates_truncates():
    features, p = ordered_table(3, seed=4)
    result = train([(features, p), (features, -p)], max_updates=5 * 12 + 11)
    assert result.truncated and result.sweeps == 5 and result.updates == 60
    assert result.error == 10.0


def test_seeded_and_deterministic():
    table = ordered_table(5, seed=7)
    a, b, c = train([table], seed=1), train([table], seed=1), train([table], seed=2)
    assert np.array_equal(a.params.w1, b.params.w1) and a.sweeps == b.sweeps
    assert not np.array_equal(a.params.w1, c.params.w1)


def test_the_plain_references_stand_in_for_the_compiled_loops_and_only_within():
    compiled = dict(LOOPS)
    with trained_plainly():
        assert LOOPS == PLAIN and all(LOOPS[a] is not compiled[a] for a in LOOPS)
    assert LOOPS == compiled and sorted(LOOPS) == sorted(PLAIN) == ["libm", "portable"]


def assert_same_result(a, b):
    """Bitwise the same TrainResult: weights, counts, outcome and error."""
    assert np.array_equal(a.params.w1, b.params.w1) and np.array_equal(a.params.w2, b.params.w2)
    fields = ("success", "error", "sweeps", "updates", "checks", "n_controllers", "n_entries",
              "cap", "truncated")
    assert [getattr(a, f) for f in fields] == [getattr(b, f) for f in fields]


@pytest.mark.parametrize("diagonal", ["skip", "half"])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_compiled_loop_matches_plain_numpy(seed, diagonal):
    config = dataclasses.replace(PAPER, sweep_factor=20.0, diagonal=diagonal)
    tables = [ordered_table(5, seed=seed), ordered_table(4, seed=seed + 10)]
    if seed == 2:  # a failing training, run to its cap
        tables = [tables[0], (tables[0][0], -tables[0][1])]
    fast = train(tables, config=config, seed=seed)
    plain = train_plainly(tables, config=config, seed=seed)
    assert_same_result(fast, plain)


@pytest.mark.parametrize("arithmetic", ["libm", "portable"])
@pytest.mark.slow
def test_compiled_loop_is_bitwise_the_plain_loop_on_random_tables(arithmetic):
    rng = np.random.default_rng(12)
    outcomes = set()
    for trial in range(40):
        tables = []
        for _ in range(rng.integers(1, 3)):
            n = int(rng.integers(2, 7))
            tables.append(ordered_table(n, seed=trial) if rng.random() < 0.5
                          else random_table(n, rng))
        config = dataclasses.replace(PAPER, sweep_factor=float(rng.uniform(1.0, 8.0)),
                                     diagonal=("skip", "half")[trial % 2],
                                     hidden=(12, 5, 17)[trial % 3], arithmetic=arithmetic)
        budget = None if trial % 5 else int(rng.integers(1, 200))
        fast = train(tables, config=config, seed=trial, max_updates=budget)
        plain = train_plainly(tables, config=config, seed=trial, max_updates=budget)
        assert_same_result(fast, plain)
        assert fast.sweeps == 0 or not np.array_equal(fast.params.w1, train(
            tables, config=config, seed=trial, max_updates=0).params.w1)
        outcomes.add((fast.success, fast.truncated))
    assert outcomes == {(True, False), (False, False), (False, True)}  # all three endings
    # the comparison sees the last bit: a learning rate 1 ulp larger changes the weights
    table = [ordered_table(5, seed=3)]
    config = dataclasses.replace(PAPER, arithmetic=arithmetic)
    nudged = dataclasses.replace(config, learning_rate=np.nextafter(PAPER.learning_rate, 1.0))
    assert not np.array_equal(train(table, config=config).params.w1,
                              train(table, config=nudged).params.w1)


def test_sign_check_order_does_not_matter():
    # the compiled check starts where it last failed; a check never failing early must agree
    rng = np.random.default_rng(13)
    tables = [random_table(6, rng), ordered_table(6, seed=14)]
    config = dataclasses.replace(PAPER, sweep_factor=3.0)
    x, target, sign = models._samples([models._check_table(k, f, p, 6)
                                       for k, (f, p) in enumerate(tables)], config.diagonal)
    params = models.init_params(hidden=12, inputs=12, init_range=1.0, rng=np.random.default_rng(0))
    for cap in (1, 2, 5, 17):
        runs = []
        for loop in (LOOPS["libm"], PLAIN["libm"]):
            w1, w2 = params.w1.copy(), params.w2.copy()
            runs.append((loop(x, target, sign, w1, w2, 0.1, 0.1, cap, 10**9), w1, w2))
        assert runs[0][0] == runs[1][0]
        assert np.array_equal(runs[0][1], runs[1][1]) and np.array_equal(runs[0][2], runs[1][2])


def loss(w1, w2, x, t):
    o = predict(ModelParams(w1=w1, w2=w2), x[:12])
    return 0.5 * (t - o) ** 2


def numeric_step(w1, w2, x, t, lr):
    """-lr * dL/dw by central differences: what one backprop update must add."""
    g1, g2 = np.zeros_like(w1), np.zeros_like(w2)
    h = 1e-6
    for w, g in ((w1, g1), (w2, g2)):
        for idx in np.ndindex(w.shape):
            w[idx] += h
            up = loss(w1, w2, x, t)
            w[idx] -= 2 * h
            down = loss(w1, w2, x, t)
            w[idx] += h
            g[idx] = -lr * (up - down) / (2 * h)
    return g1, g2


@pytest.mark.parametrize("loop", [LOOPS["libm"], PLAIN["libm"]], ids=["compiled", "plain"])
def test_one_update_is_a_gradient_step_and_momentum_reuses_it(loop):
    rng = np.random.default_rng(8)
    params = models.init_params(hidden=12, inputs=12, init_range=1.0, rng=rng)
    x = np.append(rng.uniform(size=12), 1.0)
    w1, w2 = params.w1.copy(), params.w2.copy()
    g1, g2 = numeric_step(w1.copy(), w2.copy(), x, 1.0, lr=0.1)
    a1, a2 = w1.copy(), w2.copy()
    loop(x[None], np.array([1.0]), np.array([0.0]), a1, a2, 0.1, 0.5, 1, 10)
    np.testing.assert_allclose(a1 - w1, g1, atol=1e-9)
    np.testing.assert_allclose(a2 - w2, g2, atol=1e-9)
    # two updates on the same sample: the second adds momentum x the first step
    b1, b2 = w1.copy(), w2.copy()
    loop(np.vstack([x, x]), np.ones(2), np.zeros(2), b1, b2, 0.1, 0.5, 1, 10)
    h1, h2 = numeric_step(a1.copy(), a2.copy(), x, 1.0, lr=0.1)
    np.testing.assert_allclose(b1 - a1, 0.5 * g1 + h1, atol=1e-9)
    np.testing.assert_allclose(b2 - a2, 0.5 * g2 + h2, atol=1e-9)


def test_malformed_tables():
    features, p = ordered_table(3, seed=9)
    bad_p = p.copy()
    bad_p[0, 1] = 0
    asym = p.copy()
    asym[0, 1] = asym[1, 0] = 1
    nan = features.copy()
    nan[0, 0] = np.nan
    for tables, match in [([(features[:, :5], p)], "n x 6"), ([(features, p[:2, :2])], "n x 6"),
                          ([(features, bad_p)], "complete"), ([(features, asym)], "antisym"),
                          ([(nan, p)], "NaN")]:
        with pytest.raises(ValueError, match=match):
            train(tables)
    with pytest.raises(ValueError, match="w1"):
        ModelParams(w1=np.zeros((12, 12)), w2=np.zeros(13))
