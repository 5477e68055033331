"""The robot in PyBullet against the same robot in ODE, the original's engine.

``python -m benchmarks.ode_compare [N]``: N random controllers (weights uniform in [-1, 1],
default 200, seeded) simulated for T steps of the paper profile in each engine, and a markdown
table of how they behave:

- upside down: the body's up axis points below the horizon at the last step (tilt > 90 deg);
  ever tilted > 90 deg (or > 60 deg, the probe's "tipped"): at some step;
- distance: from the start to the last position of the body on the ground (median); path: the
  length of its track (median);
- heading change: |heading at the last step| (the start faces +y), in degrees (median);
- reached y >= Yb: the share whose body reached the barrier line at some step;
- body on the ground: the share of steps the body's touch sensor reads +1; legs down: the mean
  number of legs touching per step; airborne: the share of steps no part touches anything;
- foot speed on the ground: the median horizontal speed of a leg's lower cap centre over the
  steps it touches the ground (sliding, plus rolling on the cap: at most radius x its turn);
- 1e-6 shift: for the first 50 controllers, the median distance between the final positions
  with the weights as drawn and with every weight moved by +-1e-6 (random signs): chaos;
- ms / evaluation: the median CPU time of one evaluation, this process, one core.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
import time

import numpy as np

from repro.config import ConfigError, load_profile
from repro.physics import geometry, kinematics, simulation

SEED = 20140729
SHIFT = 1e-6
N_SHIFTED = 50


def foot_speeds(poses: np.ndarray, touch: np.ndarray, physics) -> np.ndarray:
    """The horizontal speed of each leg's lower cap centre in each step it touched the ground.

    The cap's centre is the end of the leg's cylinder: ``kinematics.part_centres`` with the
    whole leg length as the drop. Row t's touch comes from the contacts of the step from pose
    t - 1 to pose t, so the speed is that step's displacement over dt.
    """
    hinges = np.array(geometry.hinge_offsets(physics))
    feet = np.empty((len(poses), kinematics.N_PARTS, 3))
    for t, pose in enumerate(poses):
        kinematics.part_centres(pose, hinges, physics.leg_length, feet[t])
    steps = np.linalg.norm(np.diff(feet[:, 1:, :2], axis=0), axis=2) / physics.dt  # T-1 x 4
    return steps[touch[1:]]


def measure(weights: np.ndarray, physics) -> dict[str, float]:
    """The table's statistics of one engine for controllers ``weights`` (n x 44)."""
    upside, ever, distance, path, turn, reached, body, legs, cpu = ([] for _ in range(9))
    tipped, feet, air = [], [], []
    finals = []
    for w in weights:
        start = time.process_time()
        behavior, poses = simulation.evaluate_with_poses(w, physics)
        cpu.append(time.process_time() - start)
        up_z = 1.0 - 2.0 * (poses[:, 3] ** 2 + poses[:, 4] ** 2)  # R[2, 2]: the up axis's z
        upside.append(up_z[-1] < 0.0)
        ever.append(up_z.min() < 0.0)
        tipped.append(up_z.min() < 0.5)
        xy = np.vstack([physics.start_xy, behavior.xy])
        finals.append(xy[-1])
        distance.append(math.hypot(*(xy[-1] - xy[0])))
        path.append(np.hypot(*np.diff(xy, axis=0).T).sum())
        turn.append(abs(math.degrees(kinematics.heading(poses[-1]))))
        reached.append(behavior.reached(physics.barrier_y))
        body.append(np.mean(behavior.sensors[:, 1] > 0.0))
        touch = behavior.sensors[:, [3, 5, 7, 9]] > 0.0
        legs.append(np.mean(np.sum(touch, axis=1)))
        air.append(np.mean(~(behavior.sensors[:, 1:10:2] > 0.0).any(axis=1)))
        feet.append(foot_speeds(poses, touch, physics))
    rng = np.random.default_rng(SEED + 1)
    first = weights[:N_SHIFTED]
    moved = first + SHIFT * rng.choice([-1.0, 1.0], first.shape)
    shifts = [math.hypot(*(simulation.evaluate(w, physics).xy[-1] - f))
              for w, f in zip(moved, finals, strict=False)]
    return {
        "upside down at the end": np.mean(upside),
        "ever tilted > 90 deg": np.mean(ever),
        "ever tilted > 60 deg": np.mean(tipped),
        "median distance": np.median(distance),
        "median path length": np.median(path),
        "median abs heading change (deg)": np.median(turn),
        "reached y >= Yb": np.mean(reached),
        "body on the ground (share of steps)": np.mean(body),
        "legs down (mean per step)": np.mean(legs),
        "airborne (share of steps)": np.mean(air),
        "foot speed on the ground (median)": np.median(np.concatenate(feet)),
        "foot speed on the ground (90th percentile)": np.percentile(np.concatenate(feet), 90),
        f"median final shift, weights +-{SHIFT:g} (first {N_SHIFTED})": np.median(shifts),
        "ms / evaluation (CPU, median)": 1e3 * np.median(cpu),
    }


def main(n: int = 200) -> None:
    """Print the table for ``n`` random controllers."""
    paper = load_profile("paper").physics
    engines = {"PyBullet": dataclasses.replace(paper, engine="pybullet"),
               "ODE": dataclasses.replace(paper, engine="ode")}
    weights = np.random.default_rng(SEED).uniform(-1.0, 1.0, (n, 44))
    results = {name: measure(weights, physics) for name, physics in engines.items()}
    print(f"{n} random controllers, weights uniform in [-1, 1] (seed {SEED}), "
          f"T = {paper.steps}, paper profile\n")
    print("| | " + " | ".join(results) + " |")
    print("|---|" + "---|" * len(results))
    for row in next(iter(results.values())):
        print(f"| {row} | " + " | ".join(f"{r[row]:.3g}" for r in results.values()) + " |")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(prog="python -m benchmarks.ode_compare",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("n", nargs="?", type=int, default=200, help="random controllers (200)")
    n = parser.parse_args().n
    try:
        main(n)
    except ConfigError as err:  # libode is not installed
        sys.exit(f"ode_compare: {err}")
