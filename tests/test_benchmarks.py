"""`make bench`'s modules: the pieces that can break without a full run (cheap checks)."""

import argparse
import dataclasses

import numpy as np
import pytest
from testdata import DATA

from benchmarks import bench_run, bench_training, collective_share
from repro.algo import models
from repro.cli.options import refuse_borrowed_name
from repro.config import load_profile


def test_bench_run_makes_its_libm_runs_under_a_name_the_command_line_accepts(tmp_path):
    path = tmp_path / "libm.toml"
    path.write_text(bench_run.LIBM)
    refuse_borrowed_name(argparse.Namespace(profile=str(path)))  # raises if refused
    assert load_profile(path).models.arithmetic == "libm"


def test_bench_training_feeds_each_loop_what_train_model_would():
    config = dataclasses.replace(load_profile().models, arithmetic="libm")
    tables = bench_training.hard_table(6, seed=4)
    inputs = bench_training.kernel_inputs(tables, config, seed=1)
    _, (sweeps, success), w1, _ = bench_training.run_kernel(models.LOOPS["libm"], inputs,
                                                             config, cap=10**6)
    made = models.train_model(tables=tables, config=dataclasses.replace(config, sweep_factor=1e6),
                              rng=np.random.default_rng(1))
    assert success and (sweeps, success) == (made.sweeps, made.success)
    assert w1.tobytes() == made.params.w1.tobytes()


def test_the_collective_share_counts_generations_after_a_fitted_collective():
    run = {"time_s": [0.0, 10.0, 20.0, 30.0, 40.0, 50.0],
           "trainings": [{"model": "u0", "time_s": 5.0}, {"model": "u1", "time_s": 15.0},
                         {"model": "coll", "time_s": 15.0}, {"model": "u0", "time_s": 35.0},
                         {"model": "coll", "time_s": 35.0}]}
    # the collective fits at 15 s (generations at 20 and 30 use it), fails at 35 s
    assert collective_share.share(run, [True, True, True, True, False]) == (2, 6)
    assert collective_share.share(run, [True, True, False, True, True]) == (2, 6)  # 40 and 50
    assert collective_share.share(run, [True, True, True, True, True]) == (4, 6)


def test_the_collective_share_replays_a_captured_run_as_it_was_logged(tmp_path, capsys):
    collective_share.main(["capture", "--profile", str(DATA / "quick_289e371.toml"),
                           "--runs", "1", "--root", str(tmp_path), "--workers", "1"])  # checks
    out = capsys.readouterr().out
    assert "allied:" in out and "[cost] for 312 / 259" in out and "| hidden |" not in out
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "allied-9000.pkl", "opposing-9000.pkl", "single-9000.pkl"]
    with pytest.raises(SystemExit, match="holds cells out"):  # a share it cannot replay
        collective_share.main(["grid", "--profile", "code", "--root", str(tmp_path)])
