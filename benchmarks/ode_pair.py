"""Does a robot in an ODE world shared with a second one move as it does alone?

The original's client re-ran each pair it was shown, both robots in one ODE world (the arena's
bodies shared, no contact between the robots), for 1000 steps. ``python -m benchmarks.ode_pair
[N]`` builds that world with our ODE engine's robot (``repro.physics.ode``) for N random pairs
(default 20, seeded; weights cut to 6 decimals as the original's) under the code profile, and
prints, per pair, the largest difference of any pose or sensor value between each robot there
and the same controller in a world of its own. ODE solves each island of bodies on its own,
and the two robots never share one, so the expectation is zero: the client's re-run is then the
server's evaluation cut to its steps, which is how ``clients.judge_steps`` reproduces it. It
needs libode (``make ode``).
"""

from __future__ import annotations

import argparse
import ctypes
import dataclasses
import sys

import numpy as np

from repro.config import ConfigError, load_profile
from repro.physics import controller, kinematics, sensors

try:
    from repro.physics import ode
except ConfigError as err:  # libode is not installed: main says so in one line
    ode, MISSING = None, str(err)
else:
    MISSING = None

PHYSICS = dataclasses.replace(load_profile("code").physics, engine="ode", steps=1000)
WIDTH = kinematics.POSE_SIZE + sensors.N_SENSORS


def alone(w: np.ndarray) -> np.ndarray:
    """The (T, 22) record of one controller in a world of its own."""
    record = np.empty((PHYSICS.steps, WIDTH))
    ode.simulate(w, PHYSICS, record)
    return record


def together(wa: np.ndarray, wb: np.ndarray) -> np.ndarray:
    """The (2, T, 22) records of two controllers in one world, neither touching the other."""
    params = sensors.parameters(PHYSICS)
    gain = PHYSICS.position_gain / PHYSICS.dt
    with ode._one_at_a_time:
        if not getattr(ode._thread, "ready", False):
            ode._allocate(ode._ALLOCATE_ALL)
            ode._thread.ready = True
        ode._seed(0)
        world = ode._Robot(PHYSICS)
        first = (world.bodies, world.hinges, dict(world.part_of))
        bodies, parts = world._build_parts(PHYSICS)
        world.bodies = bodies
        robots = [first, (bodies, world._build_hinges(PHYSICS), parts)]
        owner = {geom: k for k, (_, _, of) in enumerate(robots) for geom in of}
        part_of = {**first[2], **parts}
        touching = [0, 0]

        def near(_data: int | None, o1: int, o2: int) -> None:
            p1, p2 = part_of.get(o1, -1), part_of.get(o2, -1)
            if (p1 >= 0) == (p2 >= 0):
                return  # two robot parts (of one robot or of both), or two static geoms
            n = ode._collide(o1, o2, ode.MAX_CONTACTS, ctypes.byref(world.contacts[0].geom),
                             ctypes.sizeof(ode._Contact))
            if n <= 0:
                return
            touching[owner[o1 if p1 >= 0 else o2]] |= 1 << max(p1, p2)
            for k in range(n):
                contact = world.contacts[k]
                joint = ode._contact_joint(world.world, world.group, ctypes.byref(contact))
                ode._attach(joint, ode._geom_body(contact.geom.g1),
                            ode._geom_body(contact.geom.g2))

        callback = ode._NEAR(near)
        record = np.empty((2, PHYSICS.steps, WIDTH))
        try:
            for t in range(PHYSICS.steps):
                touching[0] = touching[1] = 0
                ode._space_collide(world.space, None, callback)
                ode._world_step(world.world, PHYSICS.dt)
                ode._group_empty(world.group)
                for k, (w, (bodies, hinges, _)) in enumerate(zip((wa, wb), robots, strict=True)):
                    world.bodies, world.hinges = bodies, hinges
                    pose = record[k, t, :kinematics.POSE_SIZE]
                    readings = record[k, t, kinematics.POSE_SIZE:]
                    world.pose(pose)
                    sensors.read(pose, touching[k], params, readings)
                    world.command(controller.targets(w, readings, params[sensors.MOTOR_RANGE],
                                                     params[sensors.HALF_PI]),
                                  pose[7:], gain, PHYSICS.motor_force)
        finally:
            world.destroy()
    return record


def main(argv: list[str] | None = None) -> int:
    """Print one line per pair and a summary; without libode, one line and exit 2."""
    parser = argparse.ArgumentParser(prog="python -m benchmarks.ode_pair",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("n", nargs="?", type=int, default=20, help="random pairs (20)")
    n = parser.parse_args(argv).n
    if MISSING is not None:
        print(f"ode_pair: {MISSING}", file=sys.stderr)
        return 2
    rng = np.random.default_rng(2014)
    worst = 0.0
    print("| pair | largest difference, robot A | robot B | x at step 750, A alone "
          "| A in the pair |")
    print("|---|---|---|---|---|")
    for k in range(n):
        wa, wb = (controller.as_matrix(np.trunc(rng.uniform(-1, 1, 44) * 1e6) / 1e6)
                  for _ in range(2))
        pair = together(wa, wb)
        a, b = alone(wa), alone(wb)
        da, db = float(np.abs(pair[0] - a).max()), float(np.abs(pair[1] - b).max())
        worst = max(worst, da, db)
        print(f"| {k} | {da:.3g} | {db:.3g} | {a[750, 0]:.6f} | {pair[0, 750, 0]:.6f} |")
    print(f"\n{n} pairs, {PHYSICS.steps} steps: the largest difference anywhere is {worst:.3g}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
