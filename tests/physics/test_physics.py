"""The PyBullet test problem: API contract, sensors, kinematics, determinism and deception."""

from __future__ import annotations

import concurrent.futures
import dataclasses
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pybullet
import pytest
from testdata import DATA

from repro.behavior import LIGHT, TOUCH, Behavior
from repro.config import PhysicsConfig, load_profile
from repro.physics import (
    controller,
    evaluate,
    evaluate_many,
    geometry,
    goal_light,
    kinematics,
    reference_world,
    sensors,
)
from repro.stats.topview import plot_topview

PAPER = load_profile("paper").physics
SHORT = dataclasses.replace(PAPER, steps=200, middle_step=100)


def random_weights(seed: int, k: int | None = None) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return rng.uniform(-1.0, 1.0, controller.N_WEIGHTS if k is None else (k, controller.N_WEIGHTS))


def same(a: Behavior, b: Behavior) -> bool:
    return (np.array_equal(a.sensors, b.sensors) and np.array_equal(a.xy, b.xy)
            and a.middle_step == b.middle_step)


def fu(behavior: Behavior, physics) -> float:
    """Paper eq. (2), divisor 5, computed here so these tests do not depend on repro.algo."""
    raw = np.abs(behavior.light - goal_light(physics)).sum() / (5 * behavior.steps)
    return 1.0 / (1.0 + raw)


# -- the API contract ---------------------------------------------------------------------------

@pytest.mark.parametrize("bad", [np.zeros(43), np.zeros((11, 4)), np.zeros(45), [0.0] * 10])
def test_evaluate_rejects_wrong_shapes(bad):
    with pytest.raises(ValueError, match="44 weights"):
        evaluate(bad, SHORT)


@pytest.mark.parametrize("value", [np.nan, np.inf, -np.inf])
def test_evaluate_rejects_non_finite_weights(value):
    weights = np.zeros(44)
    weights[7] = value
    with pytest.raises(ValueError, match="finite"):
        evaluate(weights, SHORT)


def test_evaluate_many_rejects_wrong_shapes():
    with pytest.raises(ValueError, match="k x 44"):
        evaluate_many(np.zeros(44), SHORT)
    with pytest.raises(ValueError, match="k x 44"):
        evaluate_many(np.zeros((3, 43)), SHORT)


def test_behavior_shapes_and_ranges():
    behaviors = evaluate_many(random_weights(1, 4), PAPER)
    assert len(behaviors) == 4
    for b in behaviors:
        assert b.sensors.shape == (PAPER.steps, 11) and b.xy.shape == (PAPER.steps, 2)
        assert b.middle_step == PAPER.middle_step
        assert ((b.light >= 0) & (b.light <= 1)).all()
        assert set(np.unique(b.sensors[:, TOUCH])) <= {-1.0, 1.0}
        assert ((b.sensors[:, 10] >= 0) & (b.sensors[:, 10] <= 1)).all()
    # random controllers move: the paths differ from each other and from the start
    assert len({round(b.xy[-1, 0], 6) for b in behaviors}) == 4
    assert max(np.hypot(*b.xy[-1]) for b in behaviors) > 0.5


def test_zero_weights_stand_still_on_four_legs():
    b = evaluate(np.zeros(44), PAPER)
    assert np.abs(b.xy - PAPER.start_xy).max() < 0.01
    assert (b.sensors[:, 1] == -1).all()  # the body never touches
    assert (b.sensors[:, [3, 5, 7, 9]] == 1).all()  # every leg always does
    assert np.abs(b.sensors[:, 10] - 0.5).max() < 0.01  # still facing +y


# -- sensors and kinematics ---------------------------------------------------------------------

def test_part_centres_match_the_engine_forward_kinematics():
    built = reference_world.build(PAPER)
    rng = np.random.default_rng(3)
    params = sensors.parameters(PAPER)
    hinges = params[7:15].reshape(4, 2)
    centres = np.empty((5, 3))
    checked = 0
    for t in range(150):
        pybullet.stepSimulation(built.cid)
        if t % 15 == 0:
            targets = rng.uniform(-0.8, 0.8, 4)
            pybullet.setJointMotorControlArray(built.robot, geometry.JOINTS,
                                               pybullet.POSITION_CONTROL,
                                               targetPositions=targets, forces=[1.5] * 4,
                                               physicsClientId=built.cid)
        position, orientation = pybullet.getBasePositionAndOrientation(built.robot, built.cid)
        angles = [s[0] for s in pybullet.getJointStates(built.robot, geometry.JOINTS, built.cid)]
        kinematics.part_centres(np.array([*position, *orientation, *angles]), hinges,
                                PAPER.leg_length / 2, centres)
        links = pybullet.getLinkStates(built.robot, geometry.JOINTS, computeForwardKinematics=1,
                                       physicsClientId=built.cid)
        np.testing.assert_allclose(centres[1:], [link[0] for link in links], atol=1e-9)
        checked += 1
    assert checked == 150
    # the legs really swung and the body really moved, so the check was not trivial
    assert np.ptp(angles) > 0.1 or np.abs(orientation[:3]).max() > 0.01


def test_goal_light_is_the_placed_robot_reading():
    built = reference_world.build(PAPER, xy=PAPER.goal_xy)
    position, orientation = pybullet.getBasePositionAndOrientation(built.robot, built.cid)
    angles = [s[0] for s in pybullet.getJointStates(built.robot, geometry.JOINTS, built.cid)]
    readings = np.empty(11)
    sensors.read(np.array([*position, *orientation, *angles]), 0, sensors.parameters(PAPER),
                 readings)
    assert np.array_equal(readings[0:10:2], goal_light(PAPER))
    # and by hand: the body's centre 1.1 above (0, 6), the light's at (0, 5, 0.25)
    links = pybullet.getLinkStates(built.robot, geometry.JOINTS, computeForwardKinematics=1,
                                   physicsClientId=built.cid)
    centres = np.array([position] + [link[0] for link in links])
    expected = 1 - np.linalg.norm(centres - PAPER.light_position, axis=1) / PAPER.light_range
    np.testing.assert_allclose(goal_light(PAPER), expected, atol=1e-12)
    assert goal_light(PAPER)[0] == pytest.approx(1 - math.hypot(1.0, 0.85) / 40, abs=1e-12)


def test_signed_light_scale_is_twice_unit_minus_one():
    signed = dataclasses.replace(SHORT, light_scale="signed")
    # zero weights ignore the sensors, so both scales give the same trajectory
    unit_b, signed_b = evaluate(np.zeros(44), SHORT), evaluate(np.zeros(44), signed)
    assert np.array_equal(unit_b.xy, signed_b.xy)
    assert np.array_equal(signed_b.light, 2 * unit_b.light - 1)
    assert np.array_equal(goal_light(signed), 2 * goal_light(SHORT) - 1)


def test_light_saturates_beyond_its_range():
    near = dataclasses.replace(SHORT, light_range=2.0)
    readings = np.empty(11)
    sensors.read(sensors.rest_pose(near, xy=(0.0, -10.0)), 0, sensors.parameters(near), readings)
    assert (readings[LIGHT] == 0).all()
    signed = dataclasses.replace(near, light_scale="signed")
    sensors.read(sensors.rest_pose(signed, xy=(0.0, -10.0)), 0, sensors.parameters(signed),
                 readings)
    assert (readings[LIGHT] == -1).all()


@pytest.mark.parametrize(("yaw_deg", "compass"), [(0, 0.5), (90, 0.75), (-90, 0.25),
                                                   (45, 0.625), (179, 0.5 + 179 / 360)])
def test_compass_is_the_heading_from_the_y_axis(yaw_deg, compass):
    pose = sensors.rest_pose(PAPER, xy=(0.0, 0.0))
    pose[3:7] = pybullet.getQuaternionFromEuler((0.0, 0.0, math.radians(yaw_deg)))
    readings = np.empty(11)
    sensors.read(pose, 0, sensors.parameters(PAPER), readings)
    assert readings[10] == pytest.approx(compass, abs=1e-12)


def test_compass_choices_are_the_configs():
    choices = dataclasses.fields(PhysicsConfig)
    compass = next(f for f in choices if f.name == "compass")
    assert set(compass.metadata["choices"]) == set(sensors.COMPASS_PARTS)
    assert PAPER.compass == "heading"


@pytest.mark.parametrize(("compass", "yaw_deg", "value"), [
    ("parts_1_2_x", 0, 0.0), ("parts_1_2_x", 10, 10 / 360), ("parts_1_2_x", -10, 350 / 360),
    ("parts_4_3_x", 0, 0.0), ("parts_4_3_x", 90, 0.25), ("parts_4_3_x", 180, 0.5),
    ("parts_4_1_y", 0, 0.25), ("parts_4_1_y", -30, 60 / 360), ("parts_4_1_y", 120, 210 / 360),
    ("parts_3_2_y", 0, 0.25), ("parts_3_2_y", -90, 0.0), ("parts_3_2_y", 90, 0.5)])
def test_original_compass_is_the_part_vector_angle_from_x(compass, yaw_deg, value):
    physics = dataclasses.replace(PAPER, compass=compass)
    pose = sensors.rest_pose(physics, xy=(2.0, -1.0))
    pose[3:7] = pybullet.getQuaternionFromEuler((0.0, 0.0, math.radians(yaw_deg)))
    readings = np.empty(11)
    sensors.read(pose, 0, sensors.parameters(physics), readings)
    assert 0.0 <= readings[10] < 1.0
    assert _circular(readings[10] - value) < 1e-12
    heading = np.empty(11)
    sensors.read(pose, 0, sensors.parameters(PAPER), heading)
    assert np.array_equal(readings[:10], heading[:10])  # only the compass changes


def _circular(difference: float) -> float:
    """The distance of two compass values on the circle of circumference 1."""
    return abs((difference + 0.5) % 1.0 - 0.5)


def _drive(built, w, readings, physics):
    """Set the hinges' targets the controller ``w`` gives for ``readings``, as the evaluator."""
    targets = controller.targets(w, readings, math.radians(physics.motor_range_deg),
                                 math.pi / 2.0)
    pybullet.setJointMotorControlArray(
        built.robot, geometry.JOINTS, pybullet.POSITION_CONTROL, targetPositions=targets,
        targetVelocities=[0.0] * 4, positionGains=[physics.position_gain] * 4,
        velocityGains=[1.0] * 4, forces=[physics.motor_force] * 4, physicsClientId=built.cid)


@pytest.mark.parametrize("compass", [c for c in sensors.COMPASS_PARTS if c != "heading"])
def test_original_compass_follows_the_engines_part_positions(compass):
    """The compiled loop with an original compass, replayed through pybullet's Python API: each
    step's compass is the angle from +x of the engine's own link positions (not our kinematics),
    and the legs' swing moves it."""
    physics = dataclasses.replace(SHORT, compass=compass)
    a, b = sensors.COMPASS_PARTS[compass]
    weights = random_weights(7)
    behavior = evaluate(weights, physics)
    assert not np.array_equal(behavior.xy, evaluate(weights, SHORT).xy)  # the input matters
    w = controller.as_matrix(weights)
    built = reference_world.build(physics)
    expected = np.empty(physics.steps)
    for t in range(physics.steps):
        pybullet.stepSimulation(built.cid)
        links = pybullet.getLinkStates(built.robot, geometry.JOINTS, computeForwardKinematics=1,
                                       physicsClientId=built.cid)
        (xa, ya, _), (xb, yb, _) = links[a - 1][0], links[b - 1][0]
        expected[t] = (math.atan2(yb - ya, xb - xa) / (2 * math.pi)) % 1.0
        _drive(built, w, behavior.sensors[t], physics)
    got = behavior.sensors[:, 10]
    assert ((got >= 0) & (got < 1)).all()
    assert max(_circular(g - e) for g, e in zip(got, expected, strict=True)) < 1e-9
    assert np.ptp(np.unwrap(got * 2 * math.pi)) > 0.1  # it really moved


def test_touch_counts_the_barrier_and_the_ground():
    # the body's front edge 5 cm into the barrier: the body touches only the barrier
    xy = (0.0, PAPER.barrier_y - PAPER.body_size[1] / 2 + 0.05)
    built = reference_world.build(PAPER, xy=xy)
    pybullet.stepSimulation(built.cid)
    contacts = pybullet.getContactPoints(bodyA=built.robot, physicsClientId=built.cid)
    assert {c[2] for c in contacts if c[3] == -1} == {built.barrier}
    assert sensors.touch_mask(contacts, PAPER.touch_tolerance) == 0b11111
    # contacts farther apart than the tolerance do not count
    assert sensors.touch_mask(contacts, -1.0) == 0


@pytest.mark.parametrize("controller_name", ["random", "wall", "around"])
def test_each_step_is_pybullets_python_api_step(controller_name):
    """The compiled loop (Bullet's C API) against pybullet's Python API in ``reference_world``:
    replaying the evaluator's hinge targets open loop, every step's pose (the body's
    position and quaternion, the hinge angles) and contacts are the same bit for bit, so row
    ``t`` is the pose after ``t + 1`` steps and the sensors are those of that pose."""
    wall, around = _deception_weights()
    weights = {"random": random_weights(5), "wall": wall, "around": around}[controller_name]
    b = evaluate(weights, PAPER)
    w = controller.as_matrix(weights)
    params = sensors.parameters(PAPER)
    built = reference_world.build(PAPER)
    readings, touched = np.empty(11), 0
    for t in range(PAPER.steps):
        pybullet.stepSimulation(built.cid)
        position, orientation = pybullet.getBasePositionAndOrientation(built.robot, built.cid)
        angles = [s[0] for s in pybullet.getJointStates(built.robot, geometry.JOINTS, built.cid)]
        touching = sensors.touch_mask(pybullet.getContactPoints(bodyA=built.robot,
                                                                physicsClientId=built.cid),
                                      PAPER.touch_tolerance)
        touched |= touching
        sensors.read(np.array([*position, *orientation, *angles]), touching, params, readings)
        assert position[:2] == tuple(b.xy[t]), f"step {t}"
        assert np.array_equal(readings, b.sensors[t]), f"step {t}"
        _drive(built, w, b.sensors[t], PAPER)
    assert touched & 0b11110  # the legs touched something: the contacts were compared


# -- determinism --------------------------------------------------------------------------------

_CHILD = """
import sys, numpy as np
from repro.config import PhysicsConfig, load_profile
from repro.physics import evaluate_many
weights = np.load(sys.argv[1])
behaviors = evaluate_many(weights, load_profile("paper").physics)
np.savez(sys.argv[2], *[b.sensors for b in behaviors], *[b.xy for b in behaviors])
"""


def test_same_in_a_fresh_process(tmp_path):
    weights = random_weights(11, 2)
    np.save(tmp_path / "w.npy", weights)
    subprocess.run([sys.executable, "-c", _CHILD, str(tmp_path / "w.npy"), str(tmp_path / "o.npz")],
                   check=True, capture_output=True)
    child = np.load(tmp_path / "o.npz")
    here = evaluate_many(weights, PAPER)
    for k, b in enumerate(here):
        assert np.array_equal(child[f"arr_{k}"], b.sensors)
        assert np.array_equal(child[f"arr_{k + 2}"], b.xy)


def test_same_after_other_evaluations_and_after_another_config():
    weights = random_weights(21)
    first = evaluate(weights, PAPER)
    others = [random_weights(22), np.zeros(44), *_deception_weights()]
    evaluate_many(np.array(others), PAPER)
    assert same(evaluate(weights, PAPER), first)
    evaluate(weights, SHORT)
    assert same(evaluate(weights, PAPER), first)


def test_a_robot_at_the_wall_moves_the_same_whatever_was_simulated_before():
    """An evolved controller of allied run 17 (generation 181) whose path, in a world that kept
    its static bodies, hung on how many robots had been made and removed in it since its last
    reset: after 0, 1 or 4 of them it went one way, after 2, 3 or 5 another, so a run with two
    workers replayed differently (the issue of the README's example run)."""
    weights = np.load(DATA / "history_sensitive.npy")
    first = evaluate(weights, PAPER)
    rng = np.random.default_rng(0)
    for before in range(6):
        evaluate_many(rng.uniform(-1.0, 1.0, (before, controller.N_WEIGHTS)), PAPER)
        assert same(evaluate(weights, PAPER), first), before


def test_evaluate_many_is_evaluate_one_at_a_time():
    matrix = random_weights(31, 3)
    many = evaluate_many(matrix, SHORT)
    assert all(same(b, evaluate(w, SHORT)) for b, w in zip(many, matrix, strict=True))


def test_threads_evaluating_at_once_get_the_same_behaviors():
    """Threads (e.g. of a Dask worker) take turns with the process's world: no mixed worlds."""
    matrix = random_weights(51, 6)
    alone = evaluate_many(matrix, SHORT)
    interval = sys.getswitchinterval()
    sys.setswitchinterval(1e-6)  # switch threads as often as possible, even inside a build
    try:
        for _ in range(3):
            with concurrent.futures.ThreadPoolExecutor(3) as pool:
                together = list(pool.map(lambda w: evaluate(w, SHORT), matrix))
            assert all(same(a, b) for a, b in zip(alone, together, strict=True))
    finally:
        sys.setswitchinterval(interval)


# -- memory -------------------------------------------------------------------------------------

def _rss_kb() -> int:
    """The process's resident set size in kB, from /proc/self/statm."""
    with open("/proc/self/statm") as statm:
        return int(statm.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") // 1024


def test_memory_stays_flat_over_thousands_of_evaluations():
    """A robot removed from a kept world left about 10 kB in the engine (two collision shapes
    and its bookkeeping): 3,000 evaluations grew the process by about 30 MB. Each evaluation
    now resets the simulation, which frees both."""
    tiny = dataclasses.replace(PAPER, steps=3, middle_step=1)
    weights = random_weights(61)
    first = evaluate(weights, tiny)
    for _ in range(50):  # warm up the allocator
        evaluate(weights, tiny)
    before = _rss_kb()
    for _ in range(3000):
        last = evaluate(weights, tiny)
    assert _rss_kb() - before < 3000
    assert same(last, first)


def test_python_api_world_memory_stays_flat_over_thousands_of_builds():
    for _ in range(50):
        reference_world.build(SHORT)
    before = _rss_kb()
    for _ in range(3000):
        reference_world.build(SHORT)
    assert _rss_kb() - before < 3000


def test_importing_the_physics_leaves_matplotlib_out():
    code = ("import sys, repro.physics as p; assert 'matplotlib' not in sys.modules; "
            "assert not hasattr(p, 'plot_topview')")
    subprocess.run([sys.executable, "-c", code], check=True, capture_output=True)


def test_importing_and_drawing_the_figures_leaves_matplotlibs_backend_alone():
    code = ("import matplotlib as m; m.use('svg'); "
            "import repro.stats.topview, repro.stats.figure5, repro.stats.table1, "
            "repro.stats.sweep\nfrom repro.stats.plots import figure, png_bytes\n"
            "with figure(width=2, height=2) as (fig, _): png_bytes(fig)\n"
            "assert m.get_backend() == 'svg', m.get_backend()")
    subprocess.run([sys.executable, "-c", code], check=True, capture_output=True)


# -- deception ----------------------------------------------------------------------------------

def _deception_weights() -> list[np.ndarray]:
    return [np.load(DATA / "deception_wall.npy"), np.load(DATA / "deception_around.npy")]


def test_the_barrier_is_a_fitness_trap_and_going_around_is_reachable():
    """Controllers from ``python -m benchmarks.deception --save-data`` (fitness-only climb and
    waypoint climb), replayed with the current physics."""
    wall_w, around_w = _deception_weights()
    wall, around = evaluate(wall_w, PAPER), evaluate(around_w, PAPER)
    assert not wall.reached(PAPER.barrier_y)
    assert wall.xy[-1, 1] > PAPER.barrier_y - 1.5  # it ends near the barrier ...
    assert abs(wall.xy[-1, 0]) < PAPER.barrier_width / 2  # ... in front of it
    assert around.reached(PAPER.barrier_y)
    assert around.side(PAPER.barrier_y) in ("left", "right")
    assert fu(wall, PAPER) > fu(around, PAPER)  # fitness prefers the trap


def test_topview_writes_the_same_png_each_time(tmp_path):
    behaviors = evaluate_many(np.vstack([np.zeros(44), random_weights(41)]), SHORT)
    path = plot_topview(behaviors=behaviors, labels=["still", "random"], physics=SHORT,
                        path=tmp_path / "sub" / "top.png")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    again = plot_topview(behaviors=behaviors, labels=["still", "random"], physics=SHORT,
                         path=tmp_path / "again.png")
    assert again.read_bytes() == path.read_bytes()
    with pytest.raises(ValueError, match="labels"):
        plot_topview(behaviors=behaviors, labels=["one"], physics=SHORT, path=tmp_path / "x.png")


def test_each_size_has_one_owner():
    """44 weights, 11 sensors, 4 motors and 6 features are assigned in repro/behavior.py only."""
    import ast

    import repro
    from repro import behavior

    owners = {}
    for file in Path(repro.__file__).parent.rglob("*.py"):
        for node in ast.walk(ast.parse(file.read_text())):
            if isinstance(node, ast.Assign):
                for target in node.targets:
                    if isinstance(target, ast.Name) and target.id in (
                            "N_WEIGHTS", "N_SENSORS", "N_MOTORS", "N_FEATURES"):
                        owners.setdefault(target.id, []).append(file.name)
    assert owners == {name: ["behavior.py"] for name in
                      ("N_WEIGHTS", "N_SENSORS", "N_MOTORS", "N_FEATURES")}
    assert (behavior.N_WEIGHTS, behavior.N_SENSORS, behavior.N_FEATURES) == (44, 11, 6)
    assert controller.N_WEIGHTS is behavior.N_WEIGHTS and sensors.N_SENSORS is behavior.N_SENSORS
