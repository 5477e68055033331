"""`make bench`'s modules: the pieces that can break without a full run (cheap checks)."""

import argparse
import dataclasses

import numpy as np

from benchmarks import bench_run, bench_training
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
