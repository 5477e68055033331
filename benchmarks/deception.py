"""The test problem is deceptive: fitness alone leads to the barrier, yet going around works.

Run ``python -m benchmarks.deception`` (about 2 minutes on 2 cores). It measures, for both light
scales (``unit``: the paper's [0, 1]; ``signed``: the original code's [-1, 1]):

1. the unscaled fitness fu (paper eq. 2, divisor 5) of a robot parked for all T steps at
   telling places: the start, against the middle of the barrier, beside its end, just behind
   it, and at the goal. fu is flat; the barrier is a plateau;
2. fitness-only hill climbs (``SEEDS`` seeds x ``ITERATIONS`` iterations, (1+1): mutate each
   weight with probability 0.2 by N(0, 1), keep the child if not worse): where they end, their
   fu, and whether they ever reached y >= barrier_y;
3. hill climbs on a non-deceptive objective (come close to the waypoint ``WAYPOINT`` beside the
   barrier's end, beyond its line) from the same seeds: they go around, with a lower fu.

It writes ``runs/deception.png`` (the best climb of each kind per scale, and a standing robot),
prints a Markdown report, and with ``--save-data`` stores the best barrier-bound controller and
the best around-controller of the unit scale as ``tests/data/deception_wall.npy`` and
``tests/data/deception_around.npy``, which the tests replay.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path

import numpy as np

from repro.config import PhysicsConfig, load_profile
from repro.physics import evaluate, goal_light, sensors
from repro.stats.topview import plot_topview

SEEDS = 5
ITERATIONS = 300
WAYPOINT = (4.5, 3.5)
ROOT = Path(__file__).resolve().parent.parent


def unscaled_fitness(light: np.ndarray, goal: np.ndarray) -> float:
    """Paper eq. (2) with divisor 5 and no truncation (repro.algo.fitness implements it)."""
    return 1.0 / (1.0 + float(np.abs(light - goal).sum()) / (5.0 * light.shape[0]))


def parked_fitness(physics: PhysicsConfig, xy: tuple[float, float]) -> float:
    """fu of a robot standing at rest at ``xy`` for all T steps."""
    readings = np.empty(sensors.N_SENSORS)
    sensors.read(sensors.rest_pose(physics, xy=xy), 0, sensors.parameters(physics), readings)
    light = np.tile(readings[0:10:2], (physics.steps, 1))
    return unscaled_fitness(light, goal_light(physics))


def climb(scale: str, objective: str, seed: int) -> dict:
    """One (1+1) hill climb; returns the final controller and its measurements."""
    physics = dataclasses.replace(load_profile("paper").physics, light_scale=scale)
    goal = goal_light(physics)

    def score(behavior) -> float:
        if objective == "fitness":
            return unscaled_fitness(behavior.light, goal)
        return -float(np.hypot(*(behavior.xy - WAYPOINT).T).min())

    rng = np.random.default_rng([seed, 20140701])
    weights = rng.uniform(-1.0, 1.0, 44)
    best = evaluate(weights, physics)
    best_score = score(best)
    for _ in range(ITERATIONS):
        child = weights.copy()
        mask = rng.random(44) < 0.2
        child[mask] += rng.normal(0.0, 1.0, mask.sum())
        behavior = evaluate(child, physics)
        if (s := score(behavior)) >= best_score:
            weights, best, best_score = child, behavior, s
    return {"scale": scale, "objective": objective, "seed": seed, "weights": weights,
            "fu": unscaled_fitness(best.light, goal), "max_y": best.max_y,
            "end": tuple(best.xy[-1]), "reached": best.reached(physics.barrier_y),
            "score": best_score}


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--save-data", action="store_true",
                        help="store the unit-scale wall and around controllers in tests/data/")
    args = parser.parse_args(argv)
    base = load_profile("paper").physics
    print(f"Barrier {base.barrier_width:g} wide, {base.barrier_height:g} high, "
          f"{base.barrier_thickness:g} thick, near face y = {base.barrier_y:g}; "
          f"T = {base.steps}.\n")
    places = {"start": base.start_xy,
              "against the barrier": (0.0, base.barrier_y - 0.6),
              "beside its end": (base.barrier_width / 2 + 0.7, base.barrier_y - 0.6),
              "just behind it": (0.0, base.barrier_y + base.barrier_thickness + 0.6),
              "goal": base.goal_xy}
    print("### fu of a robot parked for all T steps\n")
    print("| where | (x, y) | fu, unit light | fu, signed light |")
    print("|---|---|---|---|")
    for name, xy in places.items():
        fus = [parked_fitness(dataclasses.replace(base, light_scale=s), xy)
               for s in ("unit", "signed")]
        print(f"| {name} | ({xy[0]:g}, {xy[1]:g}) | {fus[0]:.3f} | {fus[1]:.3f} |")

    jobs = [(s, o, seed) for s in ("unit", "signed") for o in ("fitness", "waypoint")
            for seed in range(SEEDS)]
    with ProcessPoolExecutor(max_workers=2, mp_context=get_context("spawn")) as pool:
        results = list(pool.map(climb, *zip(*jobs, strict=True)))
    print(f"\n### Hill climbs ({SEEDS} seeds x {ITERATIONS} iterations)\n")
    print("| light | objective | seed | fu | max y | end (x, y) | reached y >= Yb |")
    print("|---|---|---|---|---|---|---|")
    for r in results:
        print(f"| {r['scale']} | {r['objective']} | {r['seed']} | {r['fu']:.4f} | "
              f"{r['max_y']:.2f} | ({r['end'][0]:.2f}, {r['end'][1]:.2f}) | {r['reached']} |")
    print("\n| light | objective | reached | median fu |")
    print("|---|---|---|---|")
    for scale in ("unit", "signed"):
        for objective in ("fitness", "waypoint"):
            group = [r for r in results if (r["scale"], r["objective"]) == (scale, objective)]
            print(f"| {scale} | {objective} | {sum(r['reached'] for r in group)}/{len(group)} | "
                  f"{np.median([r['fu'] for r in group]):.4f} |")

    behaviors, labels = [evaluate(np.zeros(44), base)], ["zero weights (stands still)"]
    picks = {}
    for scale in ("unit", "signed"):
        physics = dataclasses.replace(base, light_scale=scale)
        wall = max((r for r in results if (r["scale"], r["objective"]) == (scale, "fitness")),
                   key=lambda r: r["fu"])
        around = max((r for r in results if (r["scale"], r["objective"]) == (scale, "waypoint")
                      and r["reached"]), key=lambda r: r["score"], default=None)
        picks[scale] = (wall, around)
        for r, what in ((wall, "fitness climb"), (around, "waypoint climb")):
            if r is not None:
                behaviors.append(evaluate(r["weights"], physics))
                labels.append(f"{scale} light, {what}, seed {r['seed']}: fu {r['fu']:.3f}")
    path = plot_topview(behaviors=behaviors, labels=labels, physics=base,
                        path=ROOT / "runs" / "deception.png",
                        title="Fitness climbs stop at the barrier; going around is reachable")
    print(f"\nWrote {path.relative_to(ROOT)}.")
    if args.save_data:
        wall, around = picks["unit"]
        if around is None:
            sys.exit("no unit-scale waypoint climb reached the barrier line; nothing saved")
        data = ROOT / "tests" / "data"
        data.mkdir(parents=True, exist_ok=True)
        np.save(data / "deception_wall.npy", wall["weights"])
        np.save(data / "deception_around.npy", around["weights"])
        print(f"Saved {data.relative_to(ROOT)}/deception_wall.npy (seed {wall['seed']}) and "
              f"deception_around.npy (seed {around['seed']}).")


if __name__ == "__main__":
    main()
