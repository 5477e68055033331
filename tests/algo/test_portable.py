"""Portable arithmetic: repro's own exp, and training and prediction built on it."""

import dataclasses
import decimal
import hashlib
import math
import os
import subprocess
import sys
from pathlib import Path

import numba
import numpy as np
import pytest
from preference_tables import ordered_table, random_table
from testdata import QUICK

from repro import store
from repro.algo import arith
from repro.algo.models import ModelParams, predict, train_model
from repro.cli import main
from repro.config import ConfigError, load_profile

PAPER = load_profile().models  # the paper profile trains in portable arithmetic


@numba.njit(error_model="numpy")
def _exp_numba(x, out):
    for i in range(x.size):
        out[i] = arith.exp(x[i])


def exp_numba(x):
    out = np.empty_like(x)
    _exp_numba(x, out)
    return out


def inputs():
    """Inputs over exp's whole range, made by exact IEEE operations only (no library draws)."""
    k = np.arange(400_000, dtype=np.float64)
    spread = (k * 0.6180339887498949) % 1.0  # fractional parts of k times the golden ratio
    return np.concatenate([spread[:200_000] * 1417.0 - 708.0, spread[200_000:] * 80.0 - 40.0,
                           (spread[:10_000] - 0.5) * 1e-6, np.arange(-4096, 4097) / 4096.0])


def test_exp_is_within_an_ulp_of_the_truth():
    x = np.random.default_rng(1).uniform(-708, 709, 3000)
    with decimal.localcontext() as ctx:
        ctx.prec = 40
        truth = np.array([float(decimal.Decimal(v).exp()) for v in x])  # correctly rounded
    ulps = np.abs(arith.exp_array(x) - truth) / np.spacing(truth)
    assert ulps.max() <= 1.0
    assert (ulps == 0).mean() > 0.5  # most are the correctly rounded double


def test_exp_numba_and_numpy_are_the_same_bits():
    x = inputs()
    assert exp_numba(x).tobytes() == arith.exp_array(x).tobytes()
    close = np.abs(x) < 700
    np.testing.assert_allclose(arith.exp_array(x[close]), np.exp(x[close]), rtol=3e-16)


def test_exp_is_pinned():
    # the same bits on every machine: this digest was taken once; if it changes, runs in
    # portable arithmetic no longer replay
    digest = hashlib.sha256(arith.exp_array(inputs()).tobytes()).hexdigest()
    assert digest == "0d890fc887e7619e685f196301eb372589cbcf1168ee24f6f2c18780ef3a8a6a"


def test_exp_edges():
    x = np.array([0.0, -0.0, 1.0, -708.0, -708.5, -1e300, -np.inf, 708.9, 709.0, 1e300, np.inf,
                  np.nan])
    for out in (arith.exp_array(x), exp_numba(x)):
        assert out[0] == 1.0 and out[1] == 1.0 and out[2] == math.exp(1.0)
        assert (out[3:7] == 0.0).all() and math.isfinite(out[7]) and (out[8:11] == np.inf).all()
        assert np.isnan(out[11])


def train(tables, config=PAPER, seed=0, **kwargs):
    return train_model(tables=tables, config=config, rng=np.random.default_rng(seed), **kwargs)


def test_a_consistent_table_is_learned_and_predict_sees_what_the_check_saw():
    features, p = ordered_table(7, seed=1)
    result = train([(features, p)])
    assert result.success and result.params.arithmetic == "portable"
    pairs = np.concatenate([features[:, None].repeat(7, 1), features[None].repeat(7, 0)], axis=2)
    q = predict(result.params, pairs)
    off = ~np.eye(7, dtype=bool)
    assert (np.sign(q - 0.5)[off] == p[off]).all()
    libm = ModelParams(w1=result.params.w1, w2=result.params.w2)
    np.testing.assert_allclose(predict(libm, pairs), q, rtol=0, atol=1e-15)


def contradicting(n, seed):
    features, p = ordered_table(n, seed)
    return [(features, p), (features, -p)]


@pytest.mark.parametrize("tables, config", [
    ([ordered_table(12, seed=7)], PAPER),  # succeeds after some hundred sweeps
    (contradicting(4, seed=3), PAPER),  # fails at the paper's cap: 40,000 sweeps
    ([random_table(9, np.random.default_rng(5))], dataclasses.replace(PAPER, sweep_factor=30.0)),
])
def test_portable_agrees_with_libm_to_1e_12(tables, config):
    libm = train(tables, config=dataclasses.replace(config, arithmetic="libm"), seed=4)
    portable = train(tables, config=config, seed=4)
    assert (portable.sweeps, portable.success) == (libm.sweeps, libm.success)
    assert np.abs(portable.params.w1 - libm.params.w1).max() < 1e-12
    assert np.abs(portable.params.w2 - libm.params.w2).max() < 1e-12
    assert not np.array_equal(portable.params.w1, libm.params.w1)  # not bitwise: a new arithmetic


def test_the_switch_is_checked_and_left_out_at_its_default():
    assert load_profile().models.arithmetic == "portable"
    libm = load_profile().replace(**{"models.arithmetic": "libm"})
    assert "arithmetic" not in libm.to_json() and "arithmetic" in load_profile().to_json()
    assert load_profile("oracle").models.arithmetic == "libm"  # as its stored runs were made
    with pytest.raises(ConfigError, match="arithmetic"):
        load_profile().replace(**{"models.arithmetic": "fast"})
    with pytest.raises(ValueError, match="arithmetic"):
        ModelParams(w1=np.zeros((12, 13)), w2=np.zeros(13), arithmetic="fast")


def _run_bytes(root, profile, env=None):
    subprocess.run([sys.executable, "-m", "repro", "run", "--profile", str(profile), "--root",
                    str(root), "--condition", "allied", "--seed", "1"], check=True,
                   capture_output=True, env=env)
    path = next(Path(root).glob("quick/*/allied/seed=0001"))
    return path, {n: (path / f"{n}.parquet").read_bytes() for n in store.TABLES}


@pytest.mark.slow
def test_a_run_does_not_depend_on_the_cpus_blas_kernel(tmp_path):
    # another CPU's OpenBLAS kernel (as on an older cluster node) rounds BLAS products
    # differently; the portable arithmetic uses none, so a run keeps its bytes
    path, here = _run_bytes(tmp_path / "here", QUICK)
    _, there = _run_bytes(tmp_path / "there", QUICK,
                          env={**os.environ, "OPENBLAS_CORETYPE": "Prescott"})
    assert here == there
    libm = tmp_path / "libm.toml"
    libm.write_text(f'extends = "{QUICK}"\nname = "quick"\n[models]\narithmetic = "libm"\n')
    assert _run_bytes(tmp_path / "libm", libm)[1]["models"] != here["models"]
    assert main(["replay", str(path)]) == 0
