"""User-model training and scoring: the numba loop against the plain numpy per-sample loop.

Both engines of ``repro.algo.models.train_model`` run the same training (same tables, same
seed, same number of sweeps), interleaved, so machine noise hits both alike; the report gives
the medians, the ratio of sample updates per second and the largest weight difference.
"""

from __future__ import annotations

import dataclasses
import os
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

from repro.algo.models import init_params, predict, train_model
from repro.algo.score import model_scores
from repro.config import load_profile

REPEATS = 7
N_CONTROLLERS = 10
SWEEPS = 40


def contradicting_tables(n: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """Two tables with opposite answers on the same controllers: training runs to its cap."""
    features = np.random.default_rng(0).uniform(size=(n, 6))
    v = features[:, 0]
    p = np.sign(v[:, None] - v[None, :]).astype(np.int8)
    return [(features, p), (features, -p)]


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
    tables = contradicting_tables(N_CONTROLLERS)
    sizes = 2 * N_CONTROLLERS
    m = 2 * N_CONTROLLERS**2
    config = dataclasses.replace(paper, sweep_factor=SWEEPS / (m / 2 - sizes))

    def run(engine: str):
        return train_model(tables=tables, config=config, rng=np.random.default_rng(1),
                           engine=engine)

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
    big_seconds, big_result = timed(lambda: train_model(
        tables=big, config=paper, rng=np.random.default_rng(2)))

    rng = np.random.default_rng(3)
    params = init_params(hidden=paper.hidden, init_range=1.0, rng=rng)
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
    print(f"\nPaper cap, failing collective model (5 + 5 controllers): {big_result.sweeps:,} "
          f"sweeps, {big_result.updates:,} updates in {big_seconds:.2f} s "
          f"({1e9 * big_seconds / big_result.updates:.0f} ns / update).")
    print(f"\nScoring a 30 x 30 population table (model_scores, vectorised): median "
          f"{1e6 * statistics.median(score_times):.0f} us over 200 calls "
          f"(a Python loop over the 900 pairs: {1e3 * loop_seconds:.1f} ms).")
    print(f"\nnumba's first compile in a fresh process (empty cache): {compile_seconds():.1f} s; "
          f"later processes load the on-disk cache.")
