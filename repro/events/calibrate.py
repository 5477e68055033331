"""Fit the cost model's two main constants to the paper's generations per run.

Single-user runs must average 312 generations in 1800 s and allied runs 259 (paper, Table 1);
opposing runs (248) are then a prediction. Per run, virtual time is spent on evaluations
(about the same number per generation whatever the constants), on training (a number of sample
updates fixed mostly by how many answers arrive, i.e. by the cadence), on forward passes
(scoring each generation, and the training's sign checks) and on bookkeeping. So for a
condition c with G_c generations,

    G_c * (e * evals_per_gen_c + f * scoring_per_gen_c + g) + u * updates_c + f * checks_c
        = duration,

which is linear in (e, u), the seconds per evaluation and per sample update, when a forward
pass keeps the profile's ratio to an update (f = r u) and bookkeeping (g) its value. Training and
scoring are charged in proportion to the models' size (``network_scale``), so u is the cost of
an update of the paper's network whatever features the profile's models see. Solve it
for the targets, rerun with the solution, repeat: each round's runs are real runs with the
previous round's constants.
"""

from __future__ import annotations

import numpy as np

from repro import pool, store
from repro.config import Config
from repro.errors import InputError
from repro.evaluations import Evaluations
from repro.events.costs import network_scale
from repro.events.run import simulate
from repro.experiment import Run
from repro.progress import bar

TARGETS = {"single": 312.0, "allied": 259.0}
FIRST_INDEX = 9000  # calibration runs use their own seeds, apart from Table 1's 0..299


def _one(args: tuple[Config, str, int, int]) -> dict[str, float]:
    """The per-run counts the fit needs (its evaluations spread over ``jobs`` processes)."""
    config, condition, index, jobs = args
    with Evaluations(jobs) as evaluations:
        tables, _, _ = simulate(config, Run.of(config, condition, index),
                                evaluations=evaluations)
    return counts(config, tables)


def counts(config: Config, tables: dict) -> dict[str, float]:
    """What the fit needs of one run's logs: generations, evaluations, updates, forwards."""
    gens = tables["generations"]
    models = tables["models"]
    times = np.asarray(gens.column("time_s"))
    first_trained = {}
    for name, t in zip(models.column("model").to_pylist(), models.column("time_s").to_pylist(),
                       strict=True):
        first_trained.setdefault(name, t)
    scored = sum(int((times >= t).sum()) for t in first_trained.values())
    size = config.evolution.population
    return {"generations": gens.num_rows,
            "evaluations": float(np.sum(gens.column("evaluations"))),
            "updates": float(np.sum(models.column("updates"))),
            "scoring": float(scored * size * size),
            "checks": float(np.sum(models.column("checks")))}


def _measure(config: Config, runs: int, workers: int, jobs: int | None,
             label: str) -> dict[str, dict[str, float]]:
    """Mean counts per condition over ``runs`` runs (a progress bar on stderr).

    Each run spreads its evaluations over ``jobs`` processes; by default (None) over the
    workers its round leaves idle, if it has fewer runs than workers.
    """
    if jobs is None:
        jobs = pool.share(workers, len(TARGETS) * runs)
    tasks = [(config, c, FIRST_INDEX + i, jobs) for c in TARGETS for i in range(runs)]
    results = []
    with pool.Pool(workers, initializer=store.keep_pandas_out) as local, \
            bar(len(tasks), desc=label) as shown:
        for result in local.map(_one, tasks):
            results.append(result)
            shown.update()
    means = {}
    for c in TARGETS:
        rows = [r for (_, cond, _, _), r in zip(tasks, results, strict=True) if cond == c]
        means[c] = {k: float(np.mean([r[k] for r in rows])) for k in rows[0]}
    return means


def solve(means: dict[str, dict[str, float]], *, config: Config) -> tuple[float, float, float]:
    """The (evaluation_s, update_s, forward_s) that give the target generation counts."""
    cost = config.cost
    ratio = cost.forward_s / cost.update_s
    scale = network_scale(config.models)
    a, b = [], []
    for c, target in TARGETS.items():
        m = means[c]
        if m["generations"] == 0:
            raise InputError(f"the {c} calibration runs made no generation in "
                             f"{config.run.duration_s:g} s: there is nothing to fit")
        per_gen = m["evaluations"] / m["generations"]
        scoring_per_gen = m["scoring"] / m["generations"]
        forwards = m["checks"] + target * scoring_per_gen
        a.append([target * per_gen, scale * (m["updates"] + ratio * forwards)])
        b.append(config.run.duration_s - target * cost.generation_s)
    e, u = np.linalg.solve(np.array(a), np.array(b))
    if e <= 0 or u <= 0:
        raise InputError(f"no positive cost model fits the targets (e={e:.4g}, u={u:.4g})")
    return float(e), float(u), float(ratio * u)


def calibrate(config: Config, *, runs: int, workers: int, rounds: int,
              jobs: int | None = None) -> str:
    """Fixed-point rounds of measure-and-solve; returns the profile's new ``[cost]`` table."""
    lines = []
    for r in range(rounds):
        means = _measure(config, runs, workers, jobs, f"calibration round {r + 1}/{rounds}")
        e, u, f = solve(means, config=config)
        lines.append(f"# round {r + 1}: " + "; ".join(
            f"{c} {m['generations']:.1f} gens" for c, m in means.items())
            + f" with evaluation_s={config.cost.evaluation_s:.6g}, "
              f"update_s={config.cost.update_s:.6g}")
        config = config.replace(**{"cost.evaluation_s": e, "cost.update_s": u,
                                   "cost.forward_s": f})
    note = (f"repro calibrate --runs {runs} --rounds {rounds}: seeds {FIRST_INDEX}.."
            f"{FIRST_INDEX + runs - 1}; last round: " + lines[-1].split(": ", 1)[1])
    return "\n".join([*lines, "[cost]", f"evaluation_s = {e:.6g}", f"update_s = {u:.6g}",
                      f"forward_s = {config.cost.forward_s:.6g}",
                      f"generation_s = {config.cost.generation_s:.6g}",
                      f'calibration = "{note}"'])
