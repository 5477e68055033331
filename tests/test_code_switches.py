"""The original code's behaviours as switches (the code profile): each does what it says, and
none changes a run of a profile that leaves it at its default."""

import dataclasses
import math

import numpy as np
import pytest
import simpy
from testdata import QUICK, QUICK_CODE

from repro import store
from repro.algo import afpo, preferences, score
from repro.algo.models import predict, train_model
from repro.algo.surrogates import CRITERIA, Surrogate
from repro.behavior import Behavior
from repro.cli import main
from repro.config import ConfigError, load_profile
from repro.events import simulate
from repro.events.clients import Query, client
from repro.events.timings import Timing
from repro.experiment import SCHEMAS, Cell, Run
from repro.physics import controller

PAPER = load_profile("paper")
CODE = load_profile("code")


def test_the_code_profile_turns_every_switch_on_and_the_paper_none():
    switches = {"physics.compass": "parts_1_2_x", "physics.controller_pi": 3.14159,
                "evolution.weight_decimals": 6, "models.validation": "half",
                "clients.judge_steps": 1000,
                "clients.newcomer": "previous_sort", "run.log_endings": True}
    for key, value in switches.items():
        section, name = key.split(".")
        assert getattr(getattr(CODE, section), name) == value, key
        assert getattr(getattr(PAPER, section), name) != value, key
        assert f'"{name}"' not in PAPER.to_json(), key  # at its default: not in the identity


@pytest.mark.parametrize(("overrides", "message"), [
    ({"clients.judge_steps": 500}, "judge_steps must be 0 or in"),
    ({"score.oracle_scale_m": 0.0}, "oracle_scale_m must be >="),
    ({"evolution.weight_decimals": 16}, "weight_decimals must be <="),
    ({"clients.newcomer": "random"}, "newcomer must be one of"),
])
def test_bad_switch_values_name_the_key(overrides, message):
    with pytest.raises(ConfigError, match=message):
        PAPER.replace(**overrides)


def test_weights_are_cut_toward_zero_as_the_original_did():
    w = np.array([0.1234567, -0.1234567, 1.9999999, -2e-7, 3.0])
    assert afpo.truncate(w, 6).tolist() == [int(v * 1e6) / 1e6 for v in w]
    assert afpo.truncate(w, -1) is w


def test_truncated_evolution_cuts_at_creation_copy_and_mutation():
    config = dataclasses.replace(CODE.evolution, population=8)
    drawn = np.random.default_rng(5).uniform(-1.0, 1.0, size=(8, 44))
    pop = afpo.random_population(size=8, init_range=1.0, rng=np.random.default_rng(5),
                                 first_id=0, decimals=6)
    assert np.array_equal(pop.weights, afpo.truncate(drawn, 6))
    assert not np.array_equal(pop.weights, drawn)
    # all of age 0: only the fittest is on the front; it parents 6 children of age 1
    nxt, _ = afpo.next_generation(pop, fitness=np.linspace(1.0, 0.2, 8),
                                  rng=np.random.default_rng(9), config=config, next_id=8)
    rng = np.random.default_rng(9)
    rng.integers(0, 1, size=6)
    noise = rng.standard_normal((6, 44))
    newcomer = rng.uniform(-1.0, 1.0, size=(1, 44))
    copies = afpo.truncate(np.repeat(pop.weights[:1], 6, axis=0), 6)
    assert np.array_equal(nxt.weights[0], pop.weights[0])  # a survivor is not cut again
    assert np.array_equal(nxt.weights[1:7], afpo.truncate(copies + noise, 6))
    assert np.array_equal(nxt.weights[7:], afpo.truncate(newcomer, 6))


def test_the_controllers_pi_scales_its_outputs():
    w = controller.as_matrix(np.full(44, 5.0))
    s = np.ones(11)
    exact = controller.targets(w, s, 1.0, math.pi / 2.0)
    code = controller.targets(w, s, 1.0, 3.14159 / 2.0)
    assert exact[0] == math.atan(55.0) / (math.pi / 2.0)
    assert code[0] == math.atan(55.0) / (3.14159 / 2.0) and code[0] > exact[0]


def test_the_graded_oracle_is_a_mean_of_sigmoids_and_orders_as_the_hard_one():
    x = np.array([0.3, -1.2, 2.0, 0.31, 0.0])
    got = score.graded_oracle_scores(CRITERIA["rightmost"].margins_x(x), scale=0.5)
    expected = (1.0 / (1.0 + np.exp(-(x[:, None] - x[None, :]) / 0.5))).mean(axis=1)
    assert np.allclose(got, expected, rtol=0, atol=1e-15)
    hard = score.oracle_scores(CRITERIA["rightmost"].margins_x(x))
    assert (np.argsort(got) == np.argsort(hard)).all()
    assert abs(got[3] - got[0]) < 0.01 < abs(hard[3] - hard[0])  # 1 cm apart: nearly equal
    left = score.graded_oracle_scores(CRITERIA["leftmost"].margins_x(x), scale=0.5)
    assert np.allclose(left, 1.0 - got, rtol=0, atol=1e-15)
    sharp = score.graded_oracle_scores(CRITERIA["rightmost"].margins_x(x), scale=1e-6)
    assert np.allclose(sharp, hard, atol=1e-9)
    with pytest.raises(ValueError, match="scale"):
        score.graded_oracle_scores(CRITERIA["rightmost"].margins_x(x), scale=0.0)


def ordered_table(n, seed):
    features = np.random.default_rng(seed).uniform(size=(n, 6))
    v = features[:, 0]
    return features, np.sign(v[:, None] - v[None, :]).astype(np.int8)


def test_held_out_training_trains_on_about_half_and_reports_the_held_out_share():
    half = dataclasses.replace(CODE.models, validation="half")
    tables = [ordered_table(12, seed=3)]
    result = train_model(tables=tables, config=half, rng=np.random.default_rng(1))
    whole = train_model(tables=tables, config=dataclasses.replace(half, validation="none"),
                        rng=np.random.default_rng(1))
    assert whole.n_entries == 144  # diagonal "half": every cell
    assert 40 < result.n_entries < 104  # about half of them
    assert 0.0 <= result.error <= (144 - result.n_entries) / 144
    assert result.error not in (half.error_failed, half.error_one_table)
    again = train_model(tables=tables, config=half, rng=np.random.default_rng(1))
    assert again.error == result.error and np.array_equal(again.params.w1, result.params.w1)
    # the model's error is what it gets wrong of the cells it never saw
    features, p = tables[0]
    rng = np.random.default_rng(1)
    rng.uniform(-1, 1, size=12 * 13 + 13)  # the weights are drawn first
    held = rng.uniform(0.0, 1.0, size=(12, 12)) >= 0.5
    pairs = np.concatenate([features[:, None].repeat(12, 1), features[None].repeat(12, 0)], 2)
    q = predict(result.params, pairs)
    wrong = held & (((q < 0.5) & (p > 0)) | ((q > 0.5) & (p < 0)))
    assert result.error == wrong.sum() / 144


def test_a_table_held_out_whole_trains_nothing():
    half = dataclasses.replace(CODE.models, validation="half")
    features, p = ordered_table(2, seed=0)
    for seed in range(40):  # some seed holds out all four cells
        result = train_model(tables=[(features, p)], config=half,
                             rng=np.random.default_rng(seed))
        assert np.isfinite(result.params.w1).all()
        if result.n_entries == 0:
            assert result.success and result.sweeps == 1 and result.updates == 0
            return
    pytest.fail("no seed held out a whole 2 x 2 table")


def test_pick_in_order_skips_the_excluded_and_their_fitness():
    fu = {5: 0.9, 3: 0.8, 7: 0.7, 1: 0.8, 2: 0.6}
    assert preferences.pick_in_order(population_ids=[5, 3, 7, 1, 2], fu=fu, excluded={5}) == 3
    assert preferences.pick_in_order(population_ids=[5, 3, 7, 1, 2], fu=fu, excluded={3}) == 5
    assert preferences.pick_in_order(population_ids=[5, 1, 7], fu=fu, excluded={5, 3}) == 7
    assert preferences.pick_in_order(population_ids=[5], fu=fu, excluded={5}) is None


def _behavior(x_at_150, y_late):
    """300 steps: x at the middle step 150, y past the line only after step 250."""
    xy = np.zeros((300, 2))
    xy[150, 0] = x_at_150
    xy[260:, 1] = y_late
    return Behavior(sensors=np.zeros((300, 11)), xy=xy, middle_step=150)


def _answers(query, judge_steps):
    env = simpy.Environment()
    inbox, outbox = simpy.Store(env), simpy.Store(env)
    env.process(client(env, surrogate=Surrogate("rightmost"), inbox=inbox, outbox=outbox,
                       start_us=0, timing=Timing(10), barrier_y=3.0, stop_on_barrier=True,
                       judge_steps=judge_steps))
    inbox.put(query)
    env.run(until=100)
    return [a.new_won for a in outbox.items]


def test_a_client_with_a_window_judges_and_stops_on_its_first_steps_only():
    late = Query(user=0, new_id=1, against_id=2, new=_behavior(1.0, 4.0),
                 against=_behavior(-1.0, 0.0))
    assert _answers(late, judge_steps=0) == []  # the whole run: shown a robot past the line
    assert _answers(late, judge_steps=250) == [True]  # its 250 steps: not yet past it
    early = dataclasses.replace(late, new=_behavior(1.0, 0.0), against=_behavior(-1.0, 4.0))
    assert _answers(early, judge_steps=261) == []
    cut = late.new.first(250)
    assert cut.steps == 250 and cut.x_middle == 1.0 and cut.max_y == 0.0


def test_a_window_must_hold_the_middle_step():
    with pytest.raises(ConfigError, match="judge_steps must be 0 or in"):
        CODE.replace(**{"clients.judge_steps": 750})
    with pytest.raises(ConfigError, match="judge_steps must be 0 or in"):
        CODE.replace(**{"clients.judge_steps": 1501})


@pytest.fixture(scope="module")
def code_run(tmp_path_factory):
    root = tmp_path_factory.mktemp("runs")
    assert main(["run", "--profile", str(QUICK_CODE), "--root", str(root), "--condition",
                 "allied", "--seed", "1"]) == 0
    return Run(Cell("quick_code", 10.0), "allied", 1).place(root)


@pytest.mark.slow
def test_a_code_profile_run_replays_identical_with_its_endings(code_run, capsys):
    assert (code_run / "endings.parquet").is_file()
    capsys.readouterr()
    assert main(["replay", str(code_run)]) == 0
    assert capsys.readouterr().out.strip() == "identical"
    config = load_profile(QUICK_CODE)
    tables, _, _ = simulate(config, Run.of(config, "allied", 1))
    stored = {**store.read_run(code_run), **store.read_extras(code_run)}
    assert sorted(tables) == sorted(stored)
    for name, table in tables.items():
        assert table.equals(stored[name].replace_schema_metadata(None)), name


def test_a_paper_run_writes_no_endings():
    config = load_profile(QUICK)
    tables, _, _ = simulate(config, Run.of(config, "single", 0))
    assert "endings" not in tables


def test_the_code_run_shows_the_originals_pairs_and_its_models_errors(code_run):
    prefs = store.read_table(code_run, "preferences")
    first = prefs.slice(0, 1).to_pylist()[0]
    assert {first["new_id"], first["against_id"]} == {0, 1}  # genomes 0 and 1
    models = store.read_table(code_run, "models").to_pylist()
    config = load_profile(QUICK_CODE)
    fixed = {config.models.error_failed, config.models.error_one_table,
             config.models.error_two_tables}
    assert models and all(0.0 <= m["error"] <= 1.0 for m in models)
    assert any(m["error"] not in fixed for m in models)


def test_endings_name_a_real_dominator(tmp_path):
    config = load_profile(QUICK_CODE).replace(**{  # a line near the start, no wall
        "physics.barrier_y": 0.3, "physics.barrier_width": 0.0,
        "clients.stop_on_barrier": False, "run.duration_s": 60.0})
    tables, _, _ = simulate(config, Run.of(config, "single", 2))
    endings = tables["endings"].to_pylist()
    assert endings, "with the line at y = 0.3 some controller past it must leave"
    gens = tables["generations"].to_pylist()
    for row in endings:
        assert gens[row["generation"]]["ended_above"] >= 1
        if row["dominators"]:
            assert row["nearest_age"] <= row["holder_age"]
            assert (row["nearest_fu"] * row["nearest_sigma"]
                    >= row["holder_fu"] * row["holder_sigma"])
            assert row["dominators_ended"] <= row["dominators"]
    assert tables["endings"].schema.equals(SCHEMAS["endings"])
