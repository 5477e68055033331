"""The ODE reference engine (``physics.engine = "ode"``): the robot in the original's engine."""

import dataclasses
import hashlib
import subprocess
import sys
import textwrap
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

from repro.config import ConfigError, load_profile
from repro.physics import controller, evaluate, kinematics, sensors

try:
    from repro.physics import ode
except ConfigError as err:  # libode missing: every test but the missing-library one skips
    ode, MISSING = None, str(err)
else:
    MISSING = ""

needs_ode = pytest.mark.skipif(ode is None, reason=f"libode is not installed ({MISSING})")

ODE = load_profile("ode").physics
SHORT = dataclasses.replace(ODE, steps=200, middle_step=100)
RANDOM = np.random.default_rng(2014).uniform(-1.0, 1.0, (3, 44))


def _digest(behavior) -> str:
    return hashlib.sha256(behavior.sensors.tobytes() + behavior.xy.tobytes()).hexdigest()


def test_the_ode_profile_differs_from_paper_only_in_the_engine():
    paper = load_profile("paper").physics
    assert paper.engine == "pybullet" and ODE.engine == "ode"
    assert dataclasses.replace(ODE, engine="pybullet") == paper


@needs_ode
def test_a_standing_robot_stays_upright_where_it_started_with_its_legs_on_the_ground():
    record = np.empty((ODE.steps, kinematics.POSE_SIZE + sensors.N_SENSORS))
    ode.simulate(np.zeros((11, 4)), ODE, record)
    poses, readings = record[:, :kinematics.POSE_SIZE], record[:, kinematics.POSE_SIZE:]
    assert np.abs(poses[:, :2]).max() < 1e-3  # the body drifts less than 1 mm in x, y
    assert np.abs(poses[:, 2] - 1.1).max() < 2e-3  # sinks into the soft contacts, < 2 mm
    assert np.abs(poses[:, 3:6]).max() < 1e-3 and np.abs(poses[:, 7:]).max() < 1e-3
    # ODE reports a contact only once the parts overlap: the legs, placed with their tips at
    # z = 0 (to rounding), first touch after the first step, and then at every step.
    assert (readings[0, 1:10:2] == -1.0).all() and (readings[1:, [3, 5, 7, 9]] == 1.0).all()
    assert (readings[:, 1] == -1.0).all()  # the body never does
    assert (readings[:, 10] == 0.5).all()  # facing +y


@needs_ode
def test_gravity_makes_a_dropped_robot_fall_freely_until_it_lands():
    robot = ode._Robot(ODE)
    try:
        for body in robot.bodies:  # lift every part by 1
            p = ode._get_position(body)
            ode._body_position(body, p[0], p[1], p[2] + 1.0)
        pose = np.empty(kinematics.POSE_SIZE)
        heights, touches = [], []
        for _ in range(100):
            touches.append(robot.step(ODE.dt))
            robot.pose(pose)
            heights.append(pose[2])
    finally:
        robot.destroy()
    heights = np.array(heights)
    n = np.arange(1, 101)
    free = 1.1 + 1.0 + ODE.gravity * ODE.dt ** 2 * n * (n + 1) / 2  # ODE's semi-implicit Euler
    landing = int(np.argmax(free <= 1.1))  # the first pose with the legs' tips at z <= 0
    assert landing > 30  # 1 m in gravity 0.5: about 2 s, 40 steps
    assert np.allclose(heights[:landing + 1], free[:landing + 1], rtol=0.0, atol=1e-9)
    # Touch comes from the collision detection at the start of the next step.
    assert touches[:landing + 1] == [0] * (landing + 1) and touches[landing + 1] != 0
    assert abs(heights[-1] - 1.1) < 0.05  # landed on its legs


@needs_ode
def test_the_pose_row_gives_the_engine_s_leg_positions_through_the_kinematics():
    w = RANDOM[0].reshape(11, 4)
    robot = ode._Robot(ODE)
    params = sensors.parameters(ODE)
    pose, readings, centres = np.empty(kinematics.POSE_SIZE), np.empty(11), np.empty((5, 3))
    try:
        for _ in range(100):
            touching = robot.step(ODE.dt)
            robot.pose(pose)
            sensors.read(pose, touching, params, readings)
            robot.command(controller.targets(w, readings, params[sensors.MOTOR_RANGE],
                                              params[sensors.HALF_PI]),
                          pose[7:], ODE.position_gain / ODE.dt, ODE.motor_force)
        engine = np.array([[ode._get_position(b)[k] for k in range(3)] for b in robot.bodies])
    finally:
        robot.destroy()
    assert np.abs(pose[7:]).max() > 0.1  # the legs have swung
    kinematics.part_centres(pose, params[7:15].reshape(4, 2), params[5], centres)
    # Within the hinges' constraint error (ODE's soft joints, default ERP 0.2): millimetres;
    # a wrong sign of the angle would put a leg 2 x 0.5 x sin(angle) > 0.1 off.
    assert np.abs(centres - engine).max() < 5e-3


@needs_ode
def test_a_random_controller_moves_the_robot():
    behavior = evaluate(RANDOM[1], SHORT)
    assert np.hypot(*(behavior.xy[-1] - behavior.xy[0])) > 0.1
    assert np.ptp(behavior.sensors[:, [3, 5, 7, 9]]) == 2.0  # some leg leaves the ground


@needs_ode
def test_the_behavior_has_the_shape_of_pybullet_s_and_starts_from_the_same_readings():
    ours = evaluate(RANDOM[2], SHORT)
    bullet = evaluate(RANDOM[2], dataclasses.replace(SHORT, engine="pybullet"))
    assert ours.sensors.shape == bullet.sensors.shape == (200, 11)
    assert ours.xy.shape == bullet.xy.shape == (200, 2)
    assert ours.sensors.dtype == bullet.sensors.dtype and ours.middle_step == bullet.middle_step
    # After the first step (motors off in both) the robot still stands at the start; after the
    # second its legs touch the ground in both.
    assert np.allclose(ours.sensors[0, 0::2], bullet.sensors[0, 0::2], rtol=0.0, atol=1e-3)
    assert np.array_equal(ours.sensors[1, 1:10:2], bullet.sensors[1, 1:10:2])
    assert ours.sensors[1, 1:10:2].tolist() == [-1.0, 1.0, 1.0, 1.0, 1.0]


@needs_ode
def test_the_same_weights_give_bitwise_the_same_behavior_after_others_and_in_a_new_process():
    first = _digest(evaluate(RANDOM[0], SHORT))
    for other in RANDOM[1:]:
        evaluate(other, SHORT)
    evaluate(RANDOM[1], dataclasses.replace(SHORT, engine="pybullet"))
    assert _digest(evaluate(RANDOM[0], SHORT)) == first
    script = textwrap.dedent("""
        import dataclasses, hashlib
        import numpy as np
        from repro.config import load_profile
        from repro.physics import evaluate
        physics = dataclasses.replace(load_profile("ode").physics, steps=200, middle_step=100)
        w = np.random.default_rng(2014).uniform(-1.0, 1.0, (3, 44))[0]
        b = evaluate(w, physics)
        print(hashlib.sha256(b.sensors.tobytes() + b.xy.tobytes()).hexdigest())
    """)
    fresh = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                           check=True)
    assert fresh.stdout.strip() == first


@needs_ode
def test_threads_evaluating_at_once_get_what_one_thread_gets():
    alone = [_digest(evaluate(w, SHORT)) for w in RANDOM]
    with ThreadPoolExecutor(max_workers=3) as pool:
        together = list(pool.map(lambda w: _digest(evaluate(w, SHORT)), RANDOM))
    assert together == alone


def test_without_libode_pybullet_still_runs_and_ode_fails_with_one_line(tmp_path):
    script = textwrap.dedent(f"""
        import ctypes, ctypes.util, sys
        real = ctypes.CDLL
        def no_ode(name, *args, **kwargs):
            if name and "libode" in str(name):
                raise OSError(f"{{name}}: cannot open shared object file")
            return real(name, *args, **kwargs)
        ctypes.CDLL = no_ode
        find = ctypes.util.find_library
        ctypes.util.find_library = lambda name: None if name == "ode" else find(name)
        import numpy as np
        from repro.config import load_profile
        from repro.physics import evaluate
        evaluate(np.zeros(44), load_profile("paper").physics)
        from repro.cli import main
        sys.exit(main(["run", "--profile", "ode", "--condition", "single", "--seed", "0",
                       "--duration", "60", "--root", {str(tmp_path)!r},
                       "--jobs", "1"]))  # libode is hidden in this process only
    """)
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True)
    assert done.returncode == 2, done.stderr
    errors = [line for line in done.stderr.splitlines() if line.startswith("repro: error")]
    assert len(errors) == 1 and "apt-get install libode8" in errors[0], done.stderr
    assert "Traceback" not in done.stderr
    assert not any(tmp_path.rglob("*.parquet"))
