"""One evaluation of 1,000 steps: the project's evaluator against a naive loop and the floor.

Four loops run on the same world, interleaved controller by controller so the shared machine's
noise hits all of them alike:

1. the evaluator, ``repro.physics.evaluate`` (compiled, through Bullet's C API);
2. the same closed loop through pybullet's Python API, one call per read (the body's pose, the
   hinge angles, the contacts) and the compiled sensors and network: what the C API saves;
3. a naive closed loop, as a first implementation would write it: one engine call per part per
   step (``getBasePositionAndOrientation`` and ``getLinkState`` with forward kinematics per leg,
   ``getContactPoints`` per part, ``setJointMotorControl2`` per joint) and numpy for the sensors
   and the network;
4. the physics floor: the evaluator's own hinge targets (recomputed from its sensor series)
   replayed open loop through pybullet, only ``stepSimulation`` and, like the evaluator, a motor
   command when the targets change. It must end in the evaluator's pose bit for bit, which
   checks that sensing does not disturb the physics.

Two sets of controllers: random (uniform weights in [-1, 1], they tumble and walk) and
contact-heavy (all weights zero, standing still on four legs). Targets: evaluator at least 2.5x
faster than naive, at most 1.5x the floor, median at most 25 ms; one core.
"""

from __future__ import annotations

import argparse
import math
import statistics
import time

import numpy as np
import pybullet

from repro.behavior import N_SENSORS
from repro.config import PhysicsConfig, load_profile
from repro.physics import controller, geometry, reference_world, sensors
from repro.physics.simulation import evaluate

N_RANDOM = 20
N_STANDING = 5
LOOPS = ("evaluator", "python", "naive", "floor")


def naive(weights: np.ndarray, physics: PhysicsConfig) -> np.ndarray:
    """The naive closed loop; returns the T x 11 sensor series."""
    built = reference_world.build(physics)
    robot, cid = built.robot, built.cid
    w = np.asarray(weights, dtype=np.float64).reshape(N_SENSORS, controller.N_MOTORS)
    light = np.array(physics.light_position)
    series = np.empty((physics.steps, N_SENSORS))
    for t in range(physics.steps):
        pybullet.stepSimulation(physicsClientId=cid)
        position, orientation = pybullet.getBasePositionAndOrientation(robot, physicsClientId=cid)
        centres = [position] + [
            pybullet.getLinkState(robot, j, computeForwardKinematics=1, physicsClientId=cid)[0]
            for j in geometry.JOINTS]
        touch = [
            1.0 if any(c[8] <= physics.touch_tolerance for c in pybullet.getContactPoints(
                bodyA=robot, linkIndexA=link, physicsClientId=cid)) else -1.0
            for link in (-1, *geometry.JOINTS)]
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
        for j in geometry.JOINTS:
            pybullet.setJointMotorControl2(robot, j, pybullet.POSITION_CONTROL,
                                           targetPosition=out[j], targetVelocity=0.0,
                                           positionGain=physics.position_gain, velocityGain=1.0,
                                           force=physics.motor_force, physicsClientId=cid)
    return series


def python_api(weights: np.ndarray, physics: PhysicsConfig) -> np.ndarray:
    """The evaluator's loop with pybullet's Python calls; returns the T x 11 sensor series."""
    built = reference_world.build(physics)
    robot, cid = built.robot, built.cid
    w, params = controller.as_matrix(weights), sensors.parameters(physics)
    motor_range = math.radians(physics.motor_range_deg)
    joints, mode = geometry.JOINTS, pybullet.POSITION_CONTROL
    zeros, gains = (0.0,) * 4, (physics.position_gain,) * 4
    ones, forces = (1.0,) * 4, (physics.motor_force,) * 4
    pose, series, sent = np.empty(11), np.empty((physics.steps, N_SENSORS)), None
    for t in range(physics.steps):
        pybullet.stepSimulation(cid)
        position, orientation = pybullet.getBasePositionAndOrientation(robot, cid)
        j0, j1, j2, j3 = pybullet.getJointStates(robot, joints, cid)
        pose[:] = (*position, *orientation, j0[0], j1[0], j2[0], j3[0])
        touching = sensors.touch_mask(pybullet.getContactPoints(robot, -1, -2, -2, cid),
                                      physics.touch_tolerance)
        sensors.read(pose, touching, params, series[t])
        targets = controller.targets(w, series[t], motor_range, physics.controller_pi / 2.0)
        if targets != sent:
            pybullet.setJointMotorControlArray(robot, joints, mode, targets, zeros, forces, gains,
                                               ones, cid)
            sent = targets
    return series


def replay(commands: list[tuple[float, ...]], physics: PhysicsConfig) -> tuple[float, ...]:
    """The floor: replay hinge targets open loop; returns the body's final pose."""
    built = reference_world.build(physics)
    robot, cid = built.robot, built.cid
    joints, mode = geometry.JOINTS, pybullet.POSITION_CONTROL
    zeros, gains = (0.0,) * 4, (physics.position_gain,) * 4
    ones, forces = (1.0,) * 4, (physics.motor_force,) * 4
    step, motors = pybullet.stepSimulation, pybullet.setJointMotorControlArray
    sent = None
    for targets in commands:
        step(cid)
        if targets != sent:  # as the evaluator
            motors(robot, joints, mode, targets, zeros, forces, gains, ones, cid)
            sent = targets
    position, orientation = pybullet.getBasePositionAndOrientation(robot, physicsClientId=cid)
    return position + orientation


def commands_of(weights: np.ndarray, sensors: np.ndarray, physics: PhysicsConfig) -> list:
    """The hinge targets the evaluator sent, recomputed from its sensor series (same bits)."""
    w = controller.as_matrix(weights)
    motor_range = math.radians(physics.motor_range_deg)
    half_pi = physics.controller_pi / 2.0
    return [controller.targets(w, row, motor_range, half_pi)
            for row in np.ascontiguousarray(sensors)]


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
    times = {name: {loop: [] for loop in LOOPS} for name in sets}
    builds, replay_mismatch, python_mismatch = [], 0, 0
    for name, controllers in sets.items():
        for k, weights in enumerate(controllers):
            order = LOOPS[k % 4:] + LOOPS[:k % 4]  # rotate who goes first
            behavior = evaluate(weights, physics)
            commands = commands_of(weights, behavior.sensors, physics)
            for loop in order:
                if loop == "evaluator":
                    seconds, _ = timed(evaluate, weights, physics)
                elif loop == "python":
                    seconds, series = timed(python_api, weights, physics)
                    python_mismatch += not np.array_equal(series, behavior.sensors)
                elif loop == "naive":
                    seconds, _ = timed(naive, weights, physics)
                else:
                    seconds, pose = timed(replay, commands, physics)
                    replay_mismatch += pose[:2] != tuple(behavior.xy[-1])
                times[name][loop].append(seconds * 1e3)
            builds.append(timed(reference_world.build, physics)[0] * 1e3)
    print(f"{physics.steps} steps per evaluation, dt {physics.dt}, "
          f"{physics.solver_iterations} solver iterations; CPU milliseconds per evaluation "
          f"(median), one process on one core; the four loops interleaved.\n")
    print("| controllers | n | evaluator | Python API | naive | floor | naive / evaluator "
          "| evaluator / floor | Python API / evaluator |")
    print("|---|---|---|---|---|---|---|---|---|")
    for name, loops in times.items():
        med = {loop: statistics.median(values) for loop, values in loops.items()}
        print(f"| {name} | {len(loops['evaluator'])} | {med['evaluator']:.1f} | "
              f"{med['python']:.1f} | {med['naive']:.1f} | {med['floor']:.1f} | "
              f"{med['naive'] / med['evaluator']:.2f}x | {med['evaluator'] / med['floor']:.2f}x "
              f"| {med['python'] / med['evaluator']:.2f}x |")
    print(f"\nWorld rebuild (in every loop above): median {statistics.median(builds):.2f} ms. "
          f"Floor replays ending off the evaluator's final position: {replay_mismatch} "
          f"(must be 0). Python API loops whose sensors differ from the evaluator's: "
          f"{python_mismatch} (must be 0).")
    print("Targets: naive / evaluator >= 2.5x; evaluator / floor <= 1.5x; "
          "evaluator <= 25 ms.")


if __name__ == "__main__":
    argparse.ArgumentParser(prog="python -m benchmarks.bench_physics",
                            description=__doc__.splitlines()[0]).parse_args()
    main()
