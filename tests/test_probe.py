"""The behaviour probe: its statistics on known data, its table, evolved sets and the CLI."""

import dataclasses

import numpy as np
import pyarrow as pa
import pytest
import synthetic
from command_line import exit_code

from repro import probe, store
from repro.cli.options import overrides
from repro.config import load_profile
from repro.experiment import Cell, Run
from repro.physics import evaluate

CONFIG = load_profile("paper")
TINY = dataclasses.replace(CONFIG.physics, steps=60, middle_step=30)


def _folds(n, k=5, seed=0):
    return np.random.default_rng(seed).permutation(n) % k


def test_heldout_r2_tells_linear_from_quadratic_targets():
    rng = np.random.default_rng(1)
    f = rng.normal(size=(300, 6))
    linear = f @ np.array([1.0, -2.0, 0.5, 0.0, 0.0, 3.0])
    product = f[:, 0] * f[:, 5]
    noise = rng.normal(size=300)
    folds = _folds(300)
    assert probe.heldout_r2(f, linear, folds, quadratic=False) > 0.999
    assert probe.heldout_r2(f, product, folds, quadratic=False) < 0.1
    assert probe.heldout_r2(f, product, folds, quadratic=True) > 0.98
    assert probe.heldout_r2(f, noise, folds, quadratic=True) < 0.05  # held out: no overfit


def test_pairwise_accuracy_orders_by_the_target_only_when_it_can():
    rng = np.random.default_rng(2)
    f = rng.normal(size=(150, 6))
    folds = _folds(150)
    monotone = np.exp(2.0 * f[:, 2] - 0.6 * f[:, 4])  # a linear score orders it perfectly
    assert probe.pairwise_accuracy(f, monotone, folds, rng, quadratic=False) > 0.97
    square = f[:, 1] ** 2  # a linear score cannot; a quadratic one can
    assert probe.pairwise_accuracy(f, square, folds, rng, quadratic=False) < 0.65
    assert probe.pairwise_accuracy(f, square, folds, rng, quadratic=True) > 0.95
    chance = probe.pairwise_accuracy(f, rng.normal(size=150), folds, rng, quadratic=True)
    assert abs(chance - 0.5) < 0.08


def test_measure_is_seeded_and_reads_the_behaviours():
    weights = probe.random_weights(10, seed=3)
    stats = probe.measure(weights, TINY, seed=4, folds=2)
    assert set(stats) == set(probe.COLUMNS[2:])
    assert stats == probe.measure(weights, TINY, seed=4, folds=2)
    assert stats["n"] == 10
    for key in ("tipped", "upside down", "reached y>=Yb"):
        assert 0.0 <= stats[key] <= 1.0 and (stats[key] * 10) % 1 == 0
    assert stats["median path length"] >= stats["median net distance"] > 0
    finals = [evaluate(w, TINY).xy[-1, 1] for w in weights]
    assert stats["median final y"] == pytest.approx(np.median(finals), abs=0)
    with pytest.raises(ValueError, match="at least 4 controllers"):
        probe.measure(weights[:3], TINY, folds=2)


def test_standing_still_neither_tips_nor_turns_and_a_tiny_change_moves_nothing_far():
    weights = np.vstack([np.zeros(44)] * 4 + [probe.random_weights(4, seed=5)])
    weights[:4, 0] = [0.0, 1e-3, 2e-3, 3e-3]  # light 0 -> motor 0, barely: they stand
    stats = probe.measure(weights[:4], TINY, folds=2)
    assert stats["tipped"] == 0 and stats["upside down"] == 0
    assert stats["median abs heading change (deg)"] < 1.0
    assert stats["median net distance"] < 0.05
    assert stats["median 1e-6 shift"] < 1e-4


def test_table_has_one_row_per_entry_and_the_header_columns():
    weights = probe.random_weights(8, seed=6)
    other = dataclasses.replace(TINY, compass="parts_1_2_x")
    text = probe.table([("heading", "random", weights, TINY),
                        ("parts_1_2_x", "random", weights, other)], folds=2)
    lines = text.splitlines()
    assert len(lines) == 4 and lines[0].startswith("| variant | controllers | n |")
    assert all(line.count("|") == len(probe.COLUMNS) + 1 for line in lines)
    assert lines[2].split("|")[1].strip() == "heading"
    assert lines[2] != lines[3].replace("parts_1_2_x", "heading")  # the compass changed things


def _run_with_bests(tmp_path, bests):
    """A run of the paper profile whose generations' bests are ``bests``."""
    config = CONFIG
    tables = synthetic.tables_for(profile="paper", condition="single", cadence_s=60.0,
                                  index=0, generations=len(bests))
    tables["generations"] = tables["generations"].append_column(
        "best_weights", pa.array([list(b) for b in bests], pa.list_(pa.float64())))
    path = Run(Cell("paper", 60.0), "single", 0).place(tmp_path)
    store.write_run(path, tables, provenance=synthetic.provenance(config),
                    timing={"cpu_s": 1.0})
    return path


def test_evolved_weights_are_the_distinct_bests_in_order_then_mutants(tmp_path):
    a, b = np.full(44, 0.5), np.linspace(-1, 1, 44)
    path = _run_with_bests(tmp_path, [a, a, b, a, b, b])
    got = probe.evolved_weights([path], mutants=3, scale=0.01, seed=7)
    assert got.shape == (2 + 6, 44)
    assert np.array_equal(got[0], a) and np.array_equal(got[1], b)
    assert np.abs(got[2:5] - a).max() < 0.1 and np.abs(got[5:8] - b).max() < 0.1
    assert not np.array_equal(got[2], got[3])
    assert np.array_equal(got, probe.evolved_weights([path], mutants=3, scale=0.01, seed=7))


def test_cli_probe_prints_a_row_per_variant_and_set(tmp_path, capsys):
    bests = probe.random_weights(3, seed=8)
    path = _run_with_bests(tmp_path, bests)
    out = tmp_path / "probe.md"
    assert exit_code(["probe", "--n", "6", "--folds", "2", "--set",
                      "physics.steps=40,physics.middle_step=20", "--variant",
                      "physics.compass=parts_4_1_y", "--run", str(path), "--mutants", "1",
                      "--out", str(out)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 2 + 4
    assert [line.split("|")[2].strip() for line in lines[2:]] == ["random", "evolved (6)"] * 2
    assert out.read_text().splitlines() == lines


@pytest.mark.parametrize("argv", [
    ["probe", "--n", "5"],  # fewer than 2 x folds
    ["probe", "--n", "10", "--variant", "physics.compass=north"],
    ["probe", "--n", "10", "--set", "physics.nothing=1"],
    ["probe", "--n", "10", "--variant", "compass"],
    ["probe", "--folds", "1"],
])
def test_cli_probe_bad_input_is_one_line_and_exit_2(argv, capsys):
    assert exit_code(argv) == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1


def test_cli_probe_missing_run_is_exit_2(tmp_path, capsys):
    assert exit_code(["probe", "--n", "10", "--set", "physics.steps=20,physics.middle_step=10",
                      "--run", str(tmp_path / "none")]) == 2


def test_an_override_may_be_a_list_and_a_comma_inside_it_does_not_split():
    assert overrides("physics.light_position=[2, 5.0, 0.25], physics.steps=40") == {
        "physics.light_position": [2, 5.0, 0.25], "physics.steps": 40}
    assert overrides("physics.compass=parts_4_1_y,physics.steps=40") == {
        "physics.compass": "parts_4_1_y", "physics.steps": 40}


def test_probe_help_explains_every_column_it_measures(capsys):
    assert exit_code(["probe", "--help"]) == 0
    shown = capsys.readouterr().out
    assert probe.COLUMNS_HELP.strip() in shown
    for term in ("tipped", "upside down", "heading change", "net distance", "path length",
                 "final y", "R^2 lin / quad", "pairwise lin / quad", "1e-6 shift"):
        assert term in probe.COLUMNS_HELP, term
