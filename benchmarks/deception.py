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

With ``--arena=LX,LY:GX,GY`` (repeatable; the ``=`` lets a negative LX through) it measures
arenas instead: the light at (LX, LY) at its profile's height and the goal pose at (GX, GY),
under ``--profile`` (``code`` by default: its light scale, T and fitness). Per arena: fu
parked at the same places, the fitness-only and waypoint climbs, and the verdict of the rule
of ``docs/fidelity.md``, "Which arena": the fitness-only plateau (median fu) within
``PLATEAU_TOLERANCE`` of the paper's 0.88, no fitness-only climb past the barrier line, and
at least one waypoint climb past it.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path

import numpy as np

from repro.algo.fitness import unscaled_fitness
from repro.cli.options import Parser
from repro.config import Config, FitnessConfig, PhysicsConfig, load_profile
from repro.errors import ReproError
from repro.physics import evaluate, goal_light, sensors
from repro.stats.topview import plot_topview

SEEDS = 5
ITERATIONS = 300
WAYPOINT = (4.5, 3.5)
PAPER_PLATEAU = 0.88  # paper 3.2: fitness-only search "gets stuck" at about 0.88 (Figure 5)
PLATEAU_TOLERANCE = 0.02
ARENA_M = 100.0  # a light or goal farther from the start than this: beyond any climb's reach
ROOT = Path(__file__).resolve().parent.parent


def parked_fitness(physics: PhysicsConfig, fitness: FitnessConfig,
                   xy: tuple[float, float]) -> float:
    """fu of a robot standing at rest at ``xy`` for all T steps."""
    readings = np.empty(sensors.N_SENSORS)
    sensors.read(sensors.rest_pose(physics, xy=xy), 0, sensors.parameters(physics), readings)
    light = np.tile(readings[0:10:2], (physics.steps, 1))
    return unscaled_fitness(light, goal_light(physics), config=fitness)


def climb(config: Config, objective: str, seed: int) -> dict:
    """One (1+1) hill climb in ``config``'s world; returns the final controller and its measures."""
    physics, fitness = config.physics, config.fitness
    goal = goal_light(physics)

    def score(behavior) -> float:
        if objective == "fitness":
            return unscaled_fitness(behavior.light, goal, config=fitness)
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
    return {"scale": physics.light_scale, "objective": objective, "seed": seed,
            "weights": weights, "fu": unscaled_fitness(best.light, goal, config=fitness),
            "max_y": best.max_y,
            "end": tuple(best.xy[-1]), "reached": best.reached(physics.barrier_y),
            "score": best_score}


def _places(physics: PhysicsConfig) -> dict[str, tuple[float, float]]:
    """The telling places a parked robot is measured at."""
    return {"start": physics.start_xy,
            "against the barrier": (0.0, physics.barrier_y - 0.6),
            "beside its end": (physics.barrier_width / 2 + 0.7, physics.barrier_y - 0.6),
            "just behind it": (0.0, physics.barrier_y + physics.barrier_thickness + 0.6),
            "goal": physics.goal_xy}


def _climbs(configs: list[Config]) -> Iterator[list[dict]]:
    """Fitness-only then waypoint climbs from each seed, per config as each is done (2 cores)."""
    jobs = [(c, o, seed) for c in configs for o in ("fitness", "waypoint")
            for seed in range(SEEDS)]
    with ProcessPoolExecutor(max_workers=2, mp_context=get_context("spawn")) as pool:
        done = pool.map(climb, *zip(*jobs, strict=True))
        for _ in configs:
            yield [next(done) for _ in range(2 * SEEDS)]


def _group(results: list[dict], objective: str) -> list[dict]:
    return [r for r in results if r["objective"] == objective]


def arena(text: str) -> tuple[tuple[float, float], tuple[float, float]]:
    """``LX,LY:GX,GY`` -> ((LX, LY), (GX, GY)): the light's and the goal's x and y.

    Each a finite number of metres within :data:`ARENA_M` of the start: farther, no climb
    comes near it in T steps, and minutes of climbs would measure nothing.
    """
    try:
        light, goal = (tuple(float(v) for v in part.split(",")) for part in text.split(":"))
    except ValueError:
        light = goal = ()
    if len(light) != 2 or len(goal) != 2:
        raise argparse.ArgumentTypeError(f"{text!r} is not LX,LY:GX,GY (e.g. -5,5:0,6)")
    if not all(math.isfinite(v) and abs(v) <= ARENA_M for v in (*light, *goal)):
        raise argparse.ArgumentTypeError(f"{text!r}: each coordinate must be a finite number "
                                         f"of metres within {ARENA_M:g} of the start")
    return light, goal


def arena_configs(profile: str, arenas: list) -> tuple[Config, list[Config]]:
    """The profile and each arena's config under it (ConfigError: one cannot be made)."""
    base = load_profile(profile)
    height = base.physics.light_position[2]
    return base, [base.replace(**{"physics.light_position": (*light, height),
                                  "physics.goal_xy": goal}) for light, goal in arenas]


def verdict(fitness: list[dict], waypoint: list[dict]) -> str:
    """The rule of docs/fidelity.md, "Which arena", on one arena's climbs."""
    plateau = float(np.median([r["fu"] for r in fitness]))
    misses = [why for ok, why in [
        (abs(plateau - PAPER_PLATEAU) <= PLATEAU_TOLERANCE,
         f"plateau {plateau:.3f} not within {PLATEAU_TOLERANCE} of {PAPER_PLATEAU}"),
        (not any(r["reached"] for r in fitness), "a fitness-only climb gets past"),
        (any(r["reached"] for r in waypoint), "no waypoint climb gets past")] if not ok]
    return "passes" if not misses else "; ".join(misses)


def _arenas_report(profile: str, arenas: list, base: Config, configs: list[Config]) -> None:
    print(f"Arenas under the {profile} profile: light scale {base.physics.light_scale}, "
          f"T = {base.physics.steps}, fitness divisor {base.fitness.divisor:g}; barrier "
          f"{base.physics.barrier_width:g} wide at y = {base.physics.barrier_y:g}; {SEEDS} "
          f"seeds x {ITERATIONS} iterations a climb.\n")
    names = list(_places(base.physics))
    print("| light (x, y) | goal (x, y) | " + " | ".join(f"parked: {n}" for n in names)
          + " | fitness-only: median fu (range), past | waypoint: past, median fu | rule |")
    print("|---" * (len(names) + 5) + "|")
    for (light, goal), config, results in zip(arenas, configs, _climbs(configs), strict=True):
        parked = [parked_fitness(config.physics, config.fitness, xy)
                  for xy in _places(config.physics).values()]
        fit, way = _group(results, "fitness"), _group(results, "waypoint")
        fus = [r["fu"] for r in fit]
        print(f"| ({light[0]:g}, {light[1]:g}) | ({goal[0]:g}, {goal[1]:g}) | "
              + " | ".join(f"{v:.3f}" for v in parked)
              + f" | {np.median(fus):.3f} ({min(fus):.3f}-{max(fus):.3f}), "
                f"{sum(r['reached'] for r in fit)}/{len(fit)} | "
                f"{sum(r['reached'] for r in way)}/{len(way)}, "
                f"{np.median([r['fu'] for r in way]):.3f} | {verdict(fit, way)} |", flush=True)


def _scales_report(save_data: bool) -> None:
    paper = load_profile("paper")
    configs = [paper.replace(**{"physics.light_scale": s}) for s in ("unit", "signed")]
    base = paper.physics
    print(f"Barrier {base.barrier_width:g} wide, {base.barrier_height:g} high, "
          f"{base.barrier_thickness:g} thick, near face y = {base.barrier_y:g}; "
          f"T = {base.steps}.\n")
    print("### fu of a robot parked for all T steps\n")
    print("| where | (x, y) | fu, unit light | fu, signed light |")
    print("|---|---|---|---|")
    for name, xy in _places(base).items():
        fus = [parked_fitness(c.physics, c.fitness, xy) for c in configs]
        print(f"| {name} | ({xy[0]:g}, {xy[1]:g}) | {fus[0]:.3f} | {fus[1]:.3f} |")

    per_scale = list(_climbs(configs))
    results = [r for group in per_scale for r in group]
    print(f"\n### Hill climbs ({SEEDS} seeds x {ITERATIONS} iterations)\n")
    print("| light | objective | seed | fu | max y | end (x, y) | reached y >= Yb |")
    print("|---|---|---|---|---|---|---|")
    for r in results:
        print(f"| {r['scale']} | {r['objective']} | {r['seed']} | {r['fu']:.4f} | "
              f"{r['max_y']:.2f} | ({r['end'][0]:.2f}, {r['end'][1]:.2f}) | {r['reached']} |")
    print("\n| light | objective | reached | median fu |")
    print("|---|---|---|---|")
    for config, group in zip(configs, per_scale, strict=True):
        for objective in ("fitness", "waypoint"):
            mine = _group(group, objective)
            print(f"| {config.physics.light_scale} | {objective} | "
                  f"{sum(r['reached'] for r in mine)}/{len(mine)} | "
                  f"{np.median([r['fu'] for r in mine]):.4f} |")

    behaviors, labels = [evaluate(np.zeros(44), base)], ["zero weights (stands still)"]
    picks = {}
    for config, group in zip(configs, per_scale, strict=True):
        scale = config.physics.light_scale
        wall = max(_group(group, "fitness"), key=lambda r: r["fu"])
        around = max((r for r in _group(group, "waypoint") if r["reached"]),
                     key=lambda r: r["score"], default=None)
        picks[scale] = (wall, around)
        for r, what in ((wall, "fitness climb"), (around, "waypoint climb")):
            if r is not None:
                behaviors.append(evaluate(r["weights"], config.physics))
                labels.append(f"{scale} light, {what}, seed {r['seed']}: fu {r['fu']:.3f}")
    path = plot_topview(behaviors=behaviors, labels=labels, physics=base,
                        path=ROOT / "runs" / "deception.png",
                        title="Fitness climbs stop at the barrier; going around is reachable")
    print(f"\nWrote {path.relative_to(ROOT)}.")
    if save_data:
        wall, around = picks["unit"]
        if around is None:
            sys.exit("no unit-scale waypoint climb reached the barrier line; nothing saved")
        data = ROOT / "tests" / "data"
        data.mkdir(parents=True, exist_ok=True)
        np.save(data / "deception_wall.npy", wall["weights"])
        np.save(data / "deception_around.npy", around["weights"])
        print(f"Saved {data.relative_to(ROOT)}/deception_wall.npy (seed {wall['seed']}) and "
              f"deception_around.npy (seed {around['seed']}).")


def main(argv: list[str] | None = None) -> None:
    """The report asked; bad input (an arena, a profile) is one line and exit 2, before any
    climb."""
    parser = Parser(prog="python -m benchmarks.deception",
                    description=__doc__.splitlines()[0])
    parser.add_argument("--save-data", action="store_true",
                        help="store the unit-scale wall and around controllers in tests/data/")
    parser.add_argument("--arena", type=arena, action="append", metavar="LX,LY:GX,GY",
                        help="measure this arena instead (light at LX,LY, goal pose at GX,GY; "
                             "repeatable)")
    parser.add_argument("--profile",
                        help="with --arena: the profile whose light scale, T and fitness count "
                             "(code)")
    args = parser.parse_args(argv)
    if args.profile is not None and not args.arena:
        parser.error("--profile is the profile of --arena's arenas: give --arena too")
    if args.arena:
        if args.save_data:
            parser.error("--save-data stores the unit-scale climbs: not with --arena")
        try:
            base, configs = arena_configs(args.profile or "code", args.arena)
        except ReproError as err:
            parser.error(" ".join(str(err).split()))
        _arenas_report(args.profile or "code", args.arena, base, configs)
    else:
        _scales_report(args.save_data)


if __name__ == "__main__":
    main()
