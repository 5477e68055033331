"""User-model training and scoring: the compiled loops against their reference and plain numpy.

Both compiled loops, ``libm`` (``repro.algo.models._train_libm``, bitwise the reference) and
``portable`` (``repro.algo.portable.train``, its own exp and a pipelined update), run side
by side with the reference kernel below, the loop before both, on the same inputs (same tables,
same initial weights), interleaved, so machine noise hits all alike: one training that succeeds
and one that runs to its sweep cap. The report gives the medians per sample update (sign checks
included) and the ratios, checks that ``libm`` gives bitwise the reference's weights, sweeps and
outcome, and that ``portable`` gives its sweeps and outcome with weights within 1e-12. Then the
compiled portable loop (the one runs use) against its plain numpy per-sample reference, the one
the tests hold it to bit for bit (``benchmarks/reference_training.py``), the same way.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
from unittest import mock

import numba
import numpy as np

from benchmarks.reference_training import trained_plainly
from repro.algo import models
from repro.algo.models import init_params, predict, train_model
from repro.algo.score import model_scores
from repro.config import load_profile

REPEATS = 7
KERNEL_REPEATS = 11
N_CONTROLLERS = 10
SWEEPS = 40


def contradicting_tables(n: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """Two tables with opposite answers on the same controllers: training runs to its cap."""
    features = np.random.default_rng(0).uniform(size=(n, 6))
    v = features[:, 0]
    p = np.sign(v[:, None] - v[None, :]).astype(np.int8)
    return [(features, p), (features, -p)]


def hard_table(n: int, seed: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """One consistent table ordered by a nonlinear feature function: learned in some 100 sweeps."""
    features = np.random.default_rng(seed).uniform(size=(n, 6))
    v = np.sin(6 * features[:, 0]) + np.cos(5 * features[:, 1] * features[:, 2])
    return [(features, np.sign(v[:, None] - v[None, :]).astype(np.int8))]


def kernel_inputs(tables, config, seed: int) -> tuple:
    """The compiled loop's inputs (samples, initial weights) as ``train_model`` makes them.

    A loop put in the compiled one's place for one call catches them, so they are its own.
    """
    caught = []

    def catch(x, target, sign, w1, w2, *_):
        caught.append((x, target, sign, models.ModelParams(w1=w1.copy(), w2=w2.copy(),
                                                           arithmetic=config.arithmetic)))
        return 1, True

    with mock.patch.dict(models.LOOPS, {config.arithmetic: catch}):
        train_model(tables=tables, config=config, rng=np.random.default_rng(seed))
    return caught[0]


def run_kernel(kernel, inputs, config, cap: int) -> tuple[float, tuple, np.ndarray, np.ndarray]:
    """Time one training by ``kernel``; return (seconds, (sweeps, success), w1, w2)."""
    x, target, sign, params = inputs
    w1, w2 = params.w1.copy(), params.w2.copy()
    start = time.perf_counter()
    out = kernel(x, target, sign, w1, w2, config.learning_rate, config.momentum, cap,
                 np.iinfo(np.int64).max)
    return time.perf_counter() - start, out, w1, w2


def kernel_comparison(config) -> None:
    """Print the reference kernel against both compiled loops, per sample update; check them."""
    cases = [("succeeds: one table of 10 (nonlinear order)", hard_table(10, 4), 10**9),
             ("runs to its cap: two contradicting tables of 10, cap 300 sweeps",
              contradicting_tables(10), 300)]
    kernels = {"reference": reference_kernel, "libm": models.LOOPS["libm"],
               "portable": models.LOOPS["portable"]}
    print("| training | sweeps | updates | reference us / update | libm | portable "
          "| reference / libm | reference / portable | portable - libm weights |")
    print("|---|---|---|---|---|---|---|---|---|")
    for name, tables, cap in cases:
        inputs = kernel_inputs(tables, config, seed=1)
        for kernel in kernels.values():
            run_kernel(kernel, inputs, config, 1)  # compile or load the cache
        times: dict[str, list[float]] = {k: [] for k in kernels}
        outs = {}
        for _ in range(KERNEL_REPEATS):
            for label, kernel in kernels.items():
                seconds, *outs[label] = run_kernel(kernel, inputs, config, cap)
                times[label].append(seconds)
        (sweeps, _), w1, w2 = outs["reference"]
        assert outs["libm"][0] == outs["reference"][0], "libm: sweeps or outcome differ"
        assert np.array_equal(w1, outs["libm"][1]) and np.array_equal(w2, outs["libm"][2]), \
            "libm: weights differ"
        assert outs["portable"][0] == outs["reference"][0], "portable: sweeps or outcome differ"
        diff = max(np.abs(outs["portable"][1] - w1).max(), np.abs(outs["portable"][2] - w2).max())
        assert diff < 1e-12, f"portable: weights differ by {diff:.1e}"
        updates = sweeps * inputs[0].shape[0]
        med = {k: statistics.median(t) * 1e6 / updates for k, t in times.items()}
        print(f"| {name} | {sweeps:,} | {updates:,} | {med['reference']:.3f} | {med['libm']:.3f} "
              f"| {med['portable']:.3f} | **{med['reference'] / med['libm']:.2f}x** "
              f"| **{med['reference'] / med['portable']:.2f}x** | {diff:.1e} |")
    print(f"\nMedians of {KERNEL_REPEATS} interleaved repetitions; sign checks included; libm's "
          "weights, sweeps and outcome bitwise the reference's, portable's sweeps and outcome "
          "the same and its weights within 1e-12 (checked).\n")


def timed(fn):
    start = time.perf_counter()
    out = fn()
    return time.perf_counter() - start, out


def compile_seconds() -> float:
    """The first call's cost in a fresh process with an empty numba cache."""
    code = ("import time, numpy as np; from repro.algo.models import train_model;"
            "from repro.config import load_profile; t = time.perf_counter();"
            "f = np.eye(2, 6); p = np.array([[0, 1], [-1, 0]]);"
            "train_model(tables=[(f, p)], config=load_profile().models,"
            " rng=np.random.default_rng(0)); print(time.perf_counter() - t)")
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        out = subprocess.run([sys.executable, "-c", code], env=env, check=True,
                             capture_output=True, text=True)
    return float(out.stdout.strip())


def main() -> None:
    paper = load_profile().models
    kernel_comparison(paper)
    tables = contradicting_tables(N_CONTROLLERS)
    sizes = 2 * N_CONTROLLERS
    m = 2 * N_CONTROLLERS**2
    config = dataclasses.replace(paper, sweep_factor=SWEEPS / (m / 2 - sizes))

    def run(engine: str):
        if engine == "numpy":  # the plain reference in the compiled loop's place
            with trained_plainly():
                return run("numba")
        return train_model(tables=tables, config=config, rng=np.random.default_rng(1))

    run("numba")  # compile or load the cache outside the timings
    times: dict[str, list[float]] = {"numba": [], "numpy": []}
    results = {}
    for _ in range(REPEATS):
        for engine in ("numpy", "numba"):
            seconds, results[engine] = timed(lambda e=engine: run(e))
            times[engine].append(seconds)
    fast, plain = results["numba"], results["numpy"]
    assert (fast.sweeps, fast.updates) == (plain.sweeps, plain.updates)
    diff = max(np.abs(fast.params.w1 - plain.params.w1).max(),
               np.abs(fast.params.w2 - plain.params.w2).max())
    rate = {e: fast.updates / statistics.median(t) for e, t in times.items()}

    big = contradicting_tables(5)  # a failing collective model at the paper's full cap
    big_runs = {a: timed(lambda a=a: train_model(
        tables=big, config=dataclasses.replace(paper, arithmetic=a), rng=np.random.default_rng(2)))
        for a in ("libm", "portable")}

    rng = np.random.default_rng(3)
    params = init_params(hidden=paper.hidden, inputs=12, init_range=1.0, rng=rng)
    features = rng.uniform(size=(30, 6))
    score_times = [timed(lambda: model_scores(params, features))[0] for _ in range(200)]
    loop_seconds, _ = timed(lambda: [predict(params, np.concatenate([features[j], features[i]]))
                                     for j in range(30) for i in range(30)])

    print(f"Training: two contradicting tables of {N_CONTROLLERS} controllers "
          f"({fast.n_entries} entries per sweep), {fast.sweeps} sweeps = {fast.updates} "
          f"sample updates per training, {REPEATS} interleaved repetitions.\n")
    print("| engine | median s | updates / s | us / update |")
    print("|---|---|---|---|")
    for engine in ("numpy", "numba"):
        median = statistics.median(times[engine])
        print(f"| {engine} | {median:.4f} | {rate[engine]:,.0f} | "
              f"{1e6 / rate[engine]:.3f} |")
    print(f"\nRatio numba / numpy: **{rate['numba'] / rate['numpy']:.1f}x** "
          f"(required >= 20x); same sweeps and updates; largest weight difference {diff:.1e}.")
    for arithmetic, (big_seconds, big_result) in big_runs.items():
        print(f"\nPaper cap, failing collective model (5 + 5 controllers), {arithmetic}: "
              f"{big_result.sweeps:,} sweeps, {big_result.updates:,} updates in "
              f"{big_seconds:.2f} s ({1e9 * big_seconds / big_result.updates:.0f} ns / update).")
    print(f"\nScoring a 30 x 30 population table (model_scores, vectorised): median "
          f"{1e6 * statistics.median(score_times):.0f} us over 200 calls "
          f"(a Python loop over the 900 pairs: {1e3 * loop_seconds:.1f} ms).")
    print(f"\nnumba's first compile in a fresh process (empty cache): {compile_seconds():.1f} s; "
          f"later processes load the on-disk cache.")


@numba.njit(cache=True)
def reference_kernel(x, target, sign, w1, w2, lr, momentum, cap, budget):  # pragma: no cover
    """Today's compiled loop before the rewrite (kept as is): updates w1, w2 in place."""
    n_samples, n_in = x.shape  # n_in includes the bias column
    hidden = w1.shape[0]
    pw1 = np.zeros_like(w1)
    pw2 = np.zeros_like(w2)
    h = np.empty(hidden)
    dh = np.empty(hidden)
    sweeps = 0
    while sweeps < cap and (sweeps + 1) * n_samples <= budget:
        for s in range(n_samples):
            o = w2[hidden]
            for k in range(hidden):
                a = 0.0
                for d in range(n_in):
                    a += w1[k, d] * x[s, d]
                h[k] = 1.0 / (1.0 + math.exp(-a))
                o += w2[k] * h[k]
            o = 1.0 / (1.0 + math.exp(-o))
            do = o * (1.0 - o) * (target[s] - o)
            for k in range(hidden):
                dh[k] = h[k] * (1.0 - h[k]) * do * w2[k]
            for k in range(hidden):
                for d in range(n_in):
                    g = lr * dh[k] * x[s, d]
                    w1[k, d] = (w1[k, d] + momentum * pw1[k, d]) + g
                    pw1[k, d] = g
                g = lr * do * h[k]
                w2[k] = (w2[k] + momentum * pw2[k]) + g
                pw2[k] = g
            g = lr * do
            w2[hidden] = (w2[hidden] + momentum * pw2[hidden]) + g
            pw2[hidden] = g
        sweeps += 1
        agree = True
        for s in range(n_samples):
            if sign[s] == 0.0:
                continue
            o = w2[hidden]
            for k in range(hidden):
                a = 0.0
                for d in range(n_in):
                    a += w1[k, d] * x[s, d]
                o += w2[k] * (1.0 / (1.0 + math.exp(-a)))
            o = 1.0 / (1.0 + math.exp(-o))
            if not (o - 0.5) * sign[s] > 0.0:
                agree = False
                break
        if agree:
            return sweeps, True
    return sweeps, False


if __name__ == "__main__":
    argparse.ArgumentParser(prog="python -m benchmarks.bench_training",
                            description=__doc__.splitlines()[0]).parse_args()
    main()
