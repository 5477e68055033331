"""The world of one evaluation built with pybullet's Python API: the readable reference.

The tests (and the benchmarks) replay evaluations against it; runs never use it: they go
through Bullet's C API (``bullet``), which sends the same engine commands in the same order.
The world's layout and dimensions are ``geometry``'s.

:func:`build` gives a world in the state of a new connection: it resets the simulation and
creates every body again (about 1 ms; the connection has no renderer, see :func:`client`).
Keeping the static bodies and re-creating only the robot was not the same: in a kept world the
engine's order of contact pairs depends on the bodies made and removed before it, and a robot
at the wall could take another path. The reset also frees what the engine keeps of removed
bodies and shapes, so the process's memory stays flat (the tests check it).
"""

from __future__ import annotations

from dataclasses import dataclass

import pybullet

from repro.config import PhysicsConfig
from repro.physics.geometry import (
    JOINTS,
    N_LEGS,
    body_height,
    boxes,
    hinge_offsets,
    leg_centre,
    leg_inertia,
)

_client: int | None = None


def client() -> int:
    """The process's PyBullet physics client (DIRECT mode), connected on first use.

    The connection's built-in renderer (TinyRenderer, only needed for camera images) is
    unloaded: otherwise every new body gets a tessellated visual mesh, about 0.7 ms of each
    rebuild. The physics does not use it, and the trajectories are bitwise the same without it.
    """
    global _client
    if _client is None or not pybullet.isConnected(_client):
        _client = pybullet.connect(pybullet.DIRECT)
        # loadPlugin returns the id of the already registered static plugin.
        renderer = pybullet.loadPlugin("tinyRendererPlugin", physicsClientId=_client)
        pybullet.unloadPlugin(renderer, physicsClientId=_client)
    return _client


@dataclass(frozen=True)
class World:
    """The body ids of a built world.

    Attributes:
        cid: the physics client id.
        robot: the quadruped's multibody id.
        ground: the ground plane's id.
        barrier: the barrier's id.
        light: the light cube's id.
    """

    cid: int
    robot: int
    ground: int
    barrier: int
    light: int


def build(physics: PhysicsConfig, *, xy: tuple[float, float] | None = None) -> World:
    """A world with the robot at rest at ``xy``, in the state of a new connection.

    Args:
        physics: the world's parameters.
        xy: where to place the body's centre; ``physics.start_xy`` when None.

    Returns:
        The ids of the bodies.
    """
    cid = client()
    statics = _build_statics(physics, cid)
    robot = _build_robot(physics, cid, physics.start_xy if xy is None else xy,
                         robot_shapes(physics, cid))
    return World(cid=cid, robot=robot, ground=statics.ground, barrier=statics.barrier,
                 light=statics.light)


def _build_statics(physics: PhysicsConfig, cid: int) -> World:
    """Reset the simulation, set the engine's parameters and create the static bodies."""
    pb = pybullet
    pb.resetSimulation(physicsClientId=cid)
    pb.setPhysicsEngineParameter(fixedTimeStep=physics.dt,
                                 numSolverIterations=physics.solver_iterations, numSubSteps=0,
                                 physicsClientId=cid)
    pb.setGravity(0.0, 0.0, physics.gravity, physicsClientId=cid)
    ground = pb.createMultiBody(0.0, pb.createCollisionShape(pb.GEOM_PLANE, physicsClientId=cid),
                                physicsClientId=cid)
    barrier, light = (
        pb.createMultiBody(0.0, pb.createCollisionShape(pb.GEOM_BOX, halfExtents=half,
                                                        physicsClientId=cid),
                           basePosition=centre, physicsClientId=cid)
        for half, centre in boxes(physics))
    for body in (ground, barrier, light):
        pb.changeDynamics(body, -1, lateralFriction=physics.friction, physicsClientId=cid)
    return World(cid=cid, robot=-1, ground=ground, barrier=barrier, light=light)


def robot_shapes(physics: PhysicsConfig, cid: int) -> tuple[int, int]:
    """Create the robot's collision shapes: the body box and the leg capsule.

    The capsule's frame is at the leg's centre.
    """
    pb = pybullet
    half_body = tuple(s / 2.0 for s in physics.body_size)
    body_shape = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=half_body, physicsClientId=cid)
    leg_shape = pb.createCollisionShape(pb.GEOM_CAPSULE, radius=physics.leg_radius,
                                        height=physics.leg_length,
                                        collisionFramePosition=leg_centre(physics),
                                        physicsClientId=cid)
    return body_shape, leg_shape


def _build_robot(physics: PhysicsConfig, cid: int, xy: tuple[float, float],
                 shapes: tuple[int, int]) -> int:
    """Create the quadruped at rest with its body's centre above ``xy``; returns its id."""
    pb = pybullet
    body_shape, leg_shape = shapes
    centre = leg_centre(physics)
    robot = pb.createMultiBody(
        physics.body_mass, body_shape, -1, (xy[0], xy[1], body_height(physics)),
        (0.0, 0.0, 0.0, 1.0),
        linkMasses=[physics.leg_mass] * N_LEGS,
        linkCollisionShapeIndices=[leg_shape] * N_LEGS,
        linkVisualShapeIndices=[-1] * N_LEGS,
        linkPositions=[(hx, hy, 0.0) for hx, hy in hinge_offsets(physics)],
        linkOrientations=[(0.0, 0.0, 0.0, 1.0)] * N_LEGS,
        linkInertialFramePositions=[centre] * N_LEGS,
        linkInertialFrameOrientations=[(0.0, 0.0, 0.0, 1.0)] * N_LEGS,
        linkParentIndices=[0] * N_LEGS,
        linkJointTypes=[pb.JOINT_REVOLUTE] * N_LEGS,
        linkJointAxis=[(1.0, 0.0, 0.0)] * N_LEGS,
        physicsClientId=cid)
    pb.changeDynamics(robot, -1, lateralFriction=physics.friction, linearDamping=physics.damping,
                      angularDamping=physics.damping, physicsClientId=cid)
    sphere_inertia = leg_inertia(physics)
    for joint in JOINTS:
        pb.changeDynamics(robot, joint, lateralFriction=physics.friction,
                          localInertiaDiagonal=(sphere_inertia,) * 3, physicsClientId=cid)
    pb.setJointMotorControlArray(robot, JOINTS, pb.VELOCITY_CONTROL, forces=[0.0] * N_LEGS,
                                 physicsClientId=cid)
    return robot
