"""One evaluation of 1,000 steps: the project's evaluator against a naive loop and the floor.

Three loops run on the same world (``repro.physics.world.build``), interleaved controller by
controller so the shared machine's noise hits all three alike:

1. the evaluator, ``repro.physics.evaluate``;
2. a naive closed loop, as a first implementation would write it: one engine call per part per
   step (``getBasePositionAndOrientation`` and ``getLinkState`` with forward kinematics per leg,
   ``getContactPoints`` per part, ``setJointMotorControl2`` per joint) and numpy for the sensors
   and the network;
3. the physics floor: the evaluator's own hinge targets (recomputed from its sensor series)
   replayed open loop, only ``stepSimulation`` and one motor command per step. It must end in
   the evaluator's pose bit for bit, which checks that sensing does not disturb the physics.

Two sets of controllers: random (uniform weights in [-1, 1], they tumble and walk) and
contact-heavy (all weights zero, standing still on four legs). Targets: evaluator at least 2.5x
faster than naive, at most 1.5x the floor, median at most 25 ms; one core.
"""

from __future__ import annotations

import math
import statistics
import time

import numpy as np
import pybullet

from repro.config import PhysicsConfig, load_profile
from repro.physics import controller, world
from repro.physics.sensors import N_SENSORS
from repro.physics.simulation import evaluate

N_RANDOM = 20
N_STANDING = 5
LOOPS = ("evaluator", "naive", "floor")


def naive(weights: np.ndarray, physics: PhysicsConfig) -> np.ndarray:
    """The naive closed loop; returns the T x 11 sensor series."""
    built = world.build(physics)
    robot, cid = built.robot, built.cid
    w = np.asarray(weights, dtype=np.float64).reshape(N_SENSORS, controller.N_MOTORS)
    light = np.array(physics.light_position)
    series = np.empty((physics.steps, N_SENSORS))
    for t in range(physics.steps):
        pybullet.stepSimulation(physicsClientId=cid)
        position, orientation = pybullet.getBasePositionAndOrientation(robot, physicsClientId=cid)
        centres = [position] + [
            pybullet.getLinkState(robot, j, computeForwardKinematics=1, physicsClientId=cid)[0]
            for j in world.JOINTS]
        touch = [
            1.0 if any(c[8] <= physics.touch_tolerance for c in pybullet.getContactPoints(
                bodyA=robot, linkIndexA=link, physicsClientId=cid)) else -1.0
            for link in (-1, *world.JOINTS)]
        distance = np.linalg.norm(np.array(centres) - light, axis=1)
        light_values = np.where(distance > physics.light_range, 0.0,
                                1.0 - distance / physics.light_range)
        if physics.light_scale == "signed":
            light_values = 2.0 * light_values - 1.0
        matrix = np.array(pybullet.getMatrixFromQuaternion(orientation)).reshape(3, 3)
        compass = 0.5 + math.atan2(-matrix[0, 1], matrix[1, 1]) / (2.0 * math.pi)
        s = np.empty(N_SENSORS)
        s[0:10:2], s[1:10:2], s[10] = light_values, touch, compass
        series[t] = s
        out = np.arctan(s @ w) / (np.pi / 2.0) * math.radians(physics.motor_range_deg)
        for j in world.JOINTS:
            pybullet.setJointMotorControl2(robot, j, pybullet.POSITION_CONTROL,
                                           targetPosition=out[j], targetVelocity=0.0,
                                           positionGain=physics.position_gain, velocityGain=1.0,
                                           force=physics.motor_force, physicsClientId=cid)
    return series


def replay(commands: list[tuple[float, ...]], physics: PhysicsConfig) -> tuple[float, ...]:
    """The floor: replay hinge targets open loop; returns the body's final pose."""
    built = world.build(physics)
    robot, cid = built.robot, built.cid
    joints, mode = world.JOINTS, pybullet.POSITION_CONTROL
    zeros, gains = (0.0,) * 4, (physics.position_gain,) * 4
    ones, forces = (1.0,) * 4, (physics.motor_force,) * 4
    step, motors = pybullet.stepSimulation, pybullet.setJointMotorControlArray
    for targets in commands:
        step(cid)
        motors(robot, joints, mode, targets, zeros, forces, gains, ones, cid)  # as the evaluator
    position, orientation = pybullet.getBasePositionAndOrientation(robot, physicsClientId=cid)
    return position + orientation


def commands_of(weights: np.ndarray, sensors: np.ndarray, physics: PhysicsConfig) -> list:
    """The hinge targets the evaluator sent, recomputed from its sensor series (same bits)."""
    w = controller.as_matrix(weights)
    motor_range = math.radians(physics.motor_range_deg)
    return [controller.targets(w, row, motor_range) for row in np.ascontiguousarray(sensors)]


def timed(fn, *args):
    """(CPU seconds of this process, result) of one call: robust to other jobs on the machine."""
    start = time.process_time()
    result = fn(*args)
    return time.process_time() - start, result


def main() -> None:
    physics = load_profile("paper").physics
    rng = np.random.default_rng(20140701)
    sets = {"random": [rng.uniform(-1.0, 1.0, controller.N_WEIGHTS) for _ in range(N_RANDOM)],
            "standing (zero weights)": [np.zeros(controller.N_WEIGHTS)] * N_STANDING}
    evaluate(sets["random"][0], physics)  # compile the numba kernels outside the timings
    naive(sets["random"][0], physics)
    times = {name: {"evaluator": [], "naive": [], "floor": []} for name in sets}
    builds, replay_mismatch = [], 0
    for name, controllers in sets.items():
        for k, weights in enumerate(controllers):
            order = LOOPS[k % 3:] + LOOPS[:k % 3]  # rotate who goes first
            behavior = evaluate(weights, physics)
            commands = commands_of(weights, behavior.sensors, physics)
            for loop in order:
                if loop == "evaluator":
                    seconds, _ = timed(evaluate, weights, physics)
                elif loop == "naive":
                    seconds, _ = timed(naive, weights, physics)
                else:
                    seconds, pose = timed(replay, commands, physics)
                    replay_mismatch += pose[:2] != tuple(behavior.xy[-1])
                times[name][loop].append(seconds * 1e3)
            builds.append(timed(world.build, physics)[0] * 1e3)
    print(f"{physics.steps} steps per evaluation, dt {physics.dt}, "
          f"{physics.solver_iterations} solver iterations; CPU milliseconds per evaluation "
          f"(median), one process on one core; the three loops interleaved.\n")
    print("| controllers | n | evaluator | naive | floor | naive / evaluator "
          "| evaluator / floor |")
    print("|---|---|---|---|---|---|---|")
    for name, loops in times.items():
        med = {loop: statistics.median(values) for loop, values in loops.items()}
        print(f"| {name} | {len(loops['evaluator'])} | {med['evaluator']:.1f} | "
              f"{med['naive']:.1f} | {med['floor']:.1f} | {med['naive'] / med['evaluator']:.2f}x "
              f"| {med['evaluator'] / med['floor']:.2f}x |")
    print(f"\nWorld rebuild (in every loop above): median {statistics.median(builds):.2f} ms. "
          f"Floor replays ending off the evaluator's final position: {replay_mismatch} "
          f"(must be 0).")
    print("Targets: naive / evaluator >= 2.5x; evaluator / floor <= 1.5x; "
          "evaluator <= 25 ms.")


if __name__ == "__main__":
    main()
