"""Is getting past the barrier heritable? Mutants of controllers that got around, re-simulated.

``python -m benchmarks.heritability PROFILE RUN_DIR [RUN_DIR ...]``: from each run's log, the
distinct best controllers whose body reached the barrier line (``best_max_y``), re-simulated
under PROFILE's physics; those that ENDED past it are the parents (at most 10 per run). Each
gets 10 mutants at each scale: the algorithm's own (every weight + N(0, 1) x mutation_scale /
age, the parent's logged age, as its children get) and fixed scales down to 1e-6. A lineage can
hold the original's count of a win (a controller ending past the line in each of the last 20
generations) only if the parent's children end past the line too. The table gives, per scale,
the share of mutants that end past the line and that reach it at some step.
"""

from __future__ import annotations

import sys

import numpy as np

from repro import store
from repro.config import load_profile
from repro.physics import simulation

SEED = 20140729
PER_RUN = 10
MUTANTS = 10
SCALES = ("algorithm", 0.1, 0.01, 1e-3, 1e-6)


def parents(run_dirs: list[str], physics, barrier_y: float) -> tuple[np.ndarray, np.ndarray]:
    """The weights (k, 44) and ages (k,) of each run's distinct best controllers that ended
    past the line when simulated again, at most :data:`PER_RUN` per run."""
    weights, ages = [], []
    for run_dir in run_dirs:
        gens = store.read_table(run_dir, "generations").to_pydict()
        seen: set[tuple[float, ...]] = set()
        found = 0
        for w, age, max_y in zip(gens["best_weights"], gens["best_age"], gens["best_max_y"],
                                 strict=True):
            if max_y < barrier_y or tuple(w) in seen or found == PER_RUN:
                continue
            seen.add(tuple(w))
            if simulation.evaluate(np.array(w), physics).xy[-1, 1] >= barrier_y:
                weights.append(w)
                ages.append(max(age, 1))
                found += 1
    return np.array(weights).reshape(-1, 44), np.array(ages, dtype=np.float64)


def table(profile: str, run_dirs: list[str]) -> str:
    """The Markdown table of mutants' shares past the line, one row per mutation scale."""
    config = load_profile(profile)
    physics, barrier_y = config.physics, config.physics.barrier_y
    weights, ages = parents(run_dirs, physics, barrier_y)
    if not len(weights):
        raise ValueError("no best controller of these runs ended past the barrier line")
    rng = np.random.default_rng(SEED)
    rows = [f"{len(weights)} parents (controllers that ended past y = {barrier_y:g}) from "
            f"{len(run_dirs)} runs, {MUTANTS} mutants each per scale; parents' age median "
            f"{np.median(ages):g}", "",
            "| mutation scale | mutants ending past the line | reaching it at some step |",
            "|---|---|---|"]
    for scale in SCALES:
        per_weight = (config.evolution.mutation_scale / ages if scale == "algorithm"
                      else np.full(len(ages), float(scale)))
        children = (np.repeat(weights, MUTANTS, axis=0) + rng.standard_normal(
            (len(weights) * MUTANTS, weights.shape[1])) * np.repeat(per_weight, MUTANTS)[:, None])
        behaviors = simulation.evaluate_many(children, physics)
        ended = np.mean([b.xy[-1, 1] >= barrier_y for b in behaviors])
        reached = np.mean([b.reached(barrier_y) for b in behaviors])
        label = "N(0, 1) x scale / age (the algorithm's)" if scale == "algorithm" else f"{scale:g}"
        rows.append(f"| {label} | {ended:.1%} | {reached:.1%} |")
    return "\n".join(rows)


def main(argv: list[str]) -> int:
    """Print :func:`table` for ``PROFILE RUN_DIR ...``."""
    if len(argv) < 2:
        print("usage: python -m benchmarks.heritability PROFILE RUN_DIR [RUN_DIR ...]",
              file=sys.stderr)
        return 2
    try:
        print(table(argv[0], argv[1:]))
    except ValueError as err:
        print(f"heritability: {err}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
