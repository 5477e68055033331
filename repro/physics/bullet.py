"""The closed loop without Python in it: Bullet's C client API, called from numba.

pybullet's functions are thin wrappers around Bullet's C client API, the ``b3...`` functions
that pybullet's extension module itself exports. A wrapper call costs 1-3 us of argument
parsing and tuple building, and each step reads three things (the body's pose, the hinge
angles, the contacts): about 6 us on top of the engine's 16-20 us step. This module binds the
same C functions with ctypes, opens its own DIRECT connection, builds ``reference_world``'s
world with the commands pybullet's wrappers send (same calls, same order, same values), and
runs a whole evaluation as one numba-compiled function. One state request gives the whole pose
row: the engine's q vector of this robot is the body's position, its quaternion (x, y, z, w)
and the four hinge angles, in the pose row's order.

It is the same simulation bit for bit: the tests replay an evaluation's hinge targets through
pybullet's Python API in ``reference_world.build``'s world and find every step's pose equal.
Evaluations in one process take turns with its one world (a lock), so threads never mix their
worlds.
"""

from __future__ import annotations

import atexit
import ctypes
import threading

import numba
import numpy as np

from repro.config import PhysicsConfig
from repro.physics import controller, geometry, kinematics, sensors
from repro.physics.engine import pybullet

# The C API's protocol version (pybullet.getAPIVersion()) whose structs and constants are bound
# here: that of pybullet 3.2.7, the pinned version.
API_VERSION = 202010061
if pybullet.getAPIVersion() != API_VERSION:
    raise ImportError(f"repro.physics.bullet binds Bullet's C API version {API_VERSION} "
                      f"(pybullet 3.2.7), but this pybullet has {pybullet.getAPIVersion()}")

# Status types of the C API (SharedMemoryPublic.h of pybullet 3.2.7, checked against the binary).
# (A state request is checked by b3GetStatusActualState, which returns 1 only on success.)
_STEP_DONE, _CONTACTS_DONE, _SHAPE_DONE, _BODY_DONE = 26, 39, 80, 84
_VELOCITY, _POSITION_PD = 0, 2  # joint control modes: pybullet's VELOCITY_ and POSITION_CONTROL
_CONTACT_SIZE = 176  # sizeof(b3ContactPointData); linkIndexA is int 3, contactDistance double 12
_JOINT_INFO_SIZE = 2272  # sizeof(b3JointInfo); m_qIndex is int 513, m_uIndex int 514
MAX_CONTACTS = 64  # 5 parts x 3 bodies x 4 manifold points would be 60

# PyDLL: the calls keep the GIL, as pybullet's own do, so Bullet never runs two at once.
_LIB = ctypes.PyDLL(pybullet.__file__)
_P, _I, _D = ctypes.c_uint64, ctypes.c_int, ctypes.c_double  # handles: passed as addresses
_V = ctypes.POINTER(ctypes.c_double)  # a vector, passed as a ctypes array (alive for the call)


def _bind(name: str, restype, *argtypes) -> ctypes._CFuncPtr:
    function = getattr(_LIB, name)
    function.restype, function.argtypes = restype, list(argtypes)
    return function


_connect = _bind("b3ConnectPhysicsDirect", _P)
_disconnect = _bind("b3DisconnectSharedMemory", None, _P)
_submit = _bind("b3SubmitClientCommandAndWaitStatus", _P, _P, _P)
_status = _bind("b3GetStatusType", _I, _P)
_sync_bodies = _bind("b3InitSyncBodyInfoCommand", _P, _P)
_sync_user_data = _bind("b3InitSyncUserDataCommand", _P, _P)
_custom = _bind("b3CreateCustomCommand", _P, _P)
_load_plugin = _bind("b3CustomCommandLoadPlugin", None, _P, ctypes.c_char_p)
_unload_plugin = _bind("b3CustomCommandUnloadPlugin", None, _P, _I)
_plugin_id = _bind("b3GetStatusPluginUniqueId", _I, _P)
_reset = _bind("b3InitResetSimulationCommand", _P, _P)
_reset_flags = _bind("b3InitResetSimulationSetFlags", _I, _P, _I)
_params = _bind("b3InitPhysicsParamCommand", _P, _P)
_set_iterations = _bind("b3PhysicsParamSetNumSolverIterations", _I, _P, _I)
_set_substeps = _bind("b3PhysicsParamSetNumSubSteps", _I, _P, _I)
_set_time_step = _bind("b3PhysicsParamSetTimeStep", _I, _P, _D)
_set_gravity = _bind("b3PhysicsParamSetGravity", _I, _P, _D, _D, _D)
_shape = _bind("b3CreateCollisionShapeCommandInit", _P, _P)
_add_plane = _bind("b3CreateCollisionShapeAddPlane", _I, _P, _V, _D)
_add_box = _bind("b3CreateCollisionShapeAddBox", _I, _P, _V)
_add_capsule = _bind("b3CreateCollisionShapeAddCapsule", _I, _P, _D, _D)
_shape_frame = _bind("b3CreateCollisionShapeSetChildTransform", None, _P, _I, _V, _V)
_shape_id = _bind("b3GetStatusCollisionShapeUniqueId", _I, _P)
_body = _bind("b3CreateMultiBodyCommandInit", _P, _P)
_body_base = _bind("b3CreateMultiBodyBase", _I, _P, _D, _I, _I, _V, _V, _V, _V)
_body_link = _bind("b3CreateMultiBodyLink", _I, _P, _D, _D, _D, _V, _V, _V, _V, _I, _I, _V)
_body_id = _bind("b3GetStatusBodyIndex", _I, _P)
_dynamics = _bind("b3InitChangeDynamicsInfo", _P, _P)
_set_inertia = _bind("b3ChangeDynamicsInfoSetLocalInertiaDiagonal", _I, _P, _I, _I, _V)
_set_friction = _bind("b3ChangeDynamicsInfoSetLateralFriction", _I, _P, _I, _I, _D)
_set_linear_damping = _bind("b3ChangeDynamicsInfoSetLinearDamping", _I, _P, _I, _D)
_set_angular_damping = _bind("b3ChangeDynamicsInfoSetAngularDamping", _I, _P, _I, _D)
_joint_info = _bind("b3GetJointInfo", _I, _P, _I, _I, ctypes.c_void_p)
# Called from the compiled loop:
_step = _bind("b3InitStepSimulationCommand", _P, _P)
_request_state = _bind("b3RequestActualStateCommandInit", _P, _P, _I)
_state = _bind("b3GetStatusActualState", _I, _P, _P, _P, _P, _P, _P, _P, _P)
_request_contacts = _bind("b3InitRequestContactPointInformation", _P, _P)
_filter_body_a = _bind("b3SetContactFilterBodyA", None, _P, _I)
_contacts = _bind("b3GetContactPointInformation", None, _P, _P)
_motors = _bind("b3JointControlCommandInit2", _P, _P, _I, _I)
_set_position = _bind("b3JointControlSetDesiredPosition", _I, _P, _I, _D)
_set_kp = _bind("b3JointControlSetKp", _I, _P, _I, _D)
_set_velocity = _bind("b3JointControlSetDesiredVelocity", _I, _P, _I, _D)
_set_kd = _bind("b3JointControlSetKd", _I, _P, _I, _D)
_set_force = _bind("b3JointControlSetMaximumForce", _I, _P, _I, _D)
_memcpy = ctypes.CDLL(None).memcpy
_memcpy.restype, _memcpy.argtypes = _P, [_P, _P, ctypes.c_size_t]


_client: int | None = None
_one_at_a_time = threading.Lock()  # threads (e.g. of a Dask worker) take turns with the world


def client() -> int:
    """The process's own DIRECT connection, opened as ``pybullet.connect`` opens one.

    As in ``reference_world.client``, the renderer plugin is unloaded (it only costs time).
    """
    global _client
    if _client is None:
        handle = _connect()
        _run(handle, _sync_bodies(handle))
        _run(handle, _sync_user_data(handle))
        command = _custom(handle)
        _load_plugin(command, b"tinyRendererPlugin")
        renderer = _plugin_id(_submit(handle, command))
        command = _custom(handle)
        _unload_plugin(command, renderer)
        _submit(handle, command)
        _client = handle
        atexit.register(_disconnect, handle)
    return _client


def _run(handle: int, command: int, expected: int | None = None) -> int:
    """Submit a command; returns the status handle, checking its type when ``expected``."""
    status = _submit(handle, command)
    if expected is not None and _status(status) != expected:
        raise RuntimeError(f"Bullet's C API answered status {_status(status)}, "
                           f"expected {expected}")
    return status


def _doubles(*values: float) -> ctypes.Array:
    """A C array of doubles, for a vector argument."""
    return (ctypes.c_double * len(values))(*values)


def build(physics: PhysicsConfig) -> tuple[int, int, np.ndarray, np.ndarray]:
    """``reference_world.build(physics)``'s world on this module's connection, made anew.

    The simulation is reset and every body created again, so the world is in the state of a
    new connection whatever was simulated before. Keeping the static bodies and only
    re-creating the robot was not: in a kept world the engine's order of contact pairs depends
    on the bodies made and removed before, and about one evaluation in 650 of an evolved
    population (robots at the wall) then took another path (docs/how-a-run-works.md,
    "Where the physics runs"). The reset also frees what the engine keeps of removed bodies,
    so the process's memory stays flat.

    Returns:
        The connection, the robot's body id, and the hinges' q and u indices (4,) int64.
    """
    handle = client()
    _build_statics(handle, physics)
    robot = _build_robot(handle, physics, _robot_shapes(handle, physics))
    q_index, u_index = _hinge_indices(handle, robot)
    command = _motors(handle, robot, _VELOCITY)  # the engine's default motors off
    for u in u_index.tolist():
        _set_velocity(command, u, 0.0)
        _set_kd(command, u, 1.0)
        _set_force(command, u, 0.0)
    _run(handle, command)
    return handle, robot, q_index, u_index


def _hinge_indices(handle: int, robot: int) -> tuple[np.ndarray, np.ndarray]:
    """Each hinge's index in the engine's q (positions) and u (velocities) vectors."""
    info = (ctypes.c_int32 * (_JOINT_INFO_SIZE // 4))()
    q_index, u_index = np.empty(geometry.N_LEGS, np.int64), np.empty(geometry.N_LEGS, np.int64)
    for joint in geometry.JOINTS:
        if not _joint_info(handle, robot, joint, info):
            raise RuntimeError(f"the robot has no joint {joint}")
        q_index[joint], u_index[joint] = info[513], info[514]
    if q_index.tolist() != list(range(7, kinematics.POSE_SIZE)):  # the loop copies q[0:11]
        raise RuntimeError(f"the hinges' q indices are {q_index.tolist()}, not 7-10: the engine's "
                           f"q vector is not the pose row")
    return q_index, u_index


def _build_statics(handle: int, physics: PhysicsConfig) -> None:
    """Reset the simulation, set the engine's parameters, create ground, barrier and light."""
    command = _reset(handle)
    _reset_flags(command, 0)
    _run(handle, command)
    command = _params(handle)
    _set_iterations(command, physics.solver_iterations)
    _set_substeps(command, 0)
    _set_time_step(command, physics.dt)
    _run(handle, command)
    command = _params(handle)
    _set_gravity(command, 0.0, 0.0, physics.gravity)
    _run(handle, command)
    command = _shape(handle)
    _add_plane(command, _doubles(0.0, 0.0, 1.0), 0.0)
    bodies = [_static_body(handle, _shape_of(handle, command), (0.0, 0.0, 0.0))]
    for half, centre in geometry.boxes(physics):
        command = _shape(handle)
        _add_box(command, _doubles(*half))
        bodies.append(_static_body(handle, _shape_of(handle, command), centre))
    for body in bodies:
        command = _dynamics(handle)
        _set_friction(command, body, -1, physics.friction)
        _run(handle, command)


def _shape_of(handle: int, command: int) -> int:
    return _shape_id(_run(handle, command, _SHAPE_DONE))


def _static_body(handle: int, shape: int, position: tuple[float, ...]) -> int:
    """A massless body of one shape at ``position``."""
    zero, identity = _doubles(0.0, 0.0, 0.0), _doubles(0.0, 0.0, 0.0, 1.0)
    command = _body(handle)
    _body_base(command, 0.0, shape, -1, _doubles(*position), identity, zero, identity)
    return _body_id(_run(handle, command, _BODY_DONE))


def _robot_shapes(handle: int, physics: PhysicsConfig) -> tuple[int, int]:
    """The robot's collision shapes, body box and leg capsule, as ``reference_world``'s."""
    identity = _doubles(0.0, 0.0, 0.0, 1.0)
    command = _shape(handle)
    _add_box(command, _doubles(*(s / 2.0 for s in physics.body_size)))
    body_shape = _shape_of(handle, command)
    command = _shape(handle)
    _add_capsule(command, physics.leg_radius, physics.leg_length)
    _shape_frame(command, 0, _doubles(*geometry.leg_centre(physics)), identity)
    return body_shape, _shape_of(handle, command)


def _build_robot(handle: int, physics: PhysicsConfig, shapes: tuple[int, int]) -> int:
    """The quadruped at rest at ``start_xy`` from its shapes, as in ``reference_world``."""
    zero, identity = _doubles(0.0, 0.0, 0.0), _doubles(0.0, 0.0, 0.0, 1.0)
    body_shape, leg_shape = shapes
    centre = _doubles(*geometry.leg_centre(physics))
    command = _body(handle)
    start = _doubles(*physics.start_xy, geometry.body_height(physics))
    _body_base(command, physics.body_mass, body_shape, -1, start, identity, zero, identity)
    axis = _doubles(1.0, 0.0, 0.0)
    for hx, hy in geometry.hinge_offsets(physics):
        _body_link(command, physics.leg_mass, float(leg_shape), -1.0, _doubles(hx, hy, 0.0),
                   identity, centre, identity, 0, pybullet.JOINT_REVOLUTE, axis)
    robot = _body_id(_run(handle, command, _BODY_DONE))
    command = _dynamics(handle)
    _set_friction(command, robot, -1, physics.friction)
    _set_linear_damping(command, robot, physics.damping)
    _set_angular_damping(command, robot, physics.damping)
    _run(handle, command)
    inertia = _doubles(*(geometry.leg_inertia(physics),) * 3)
    for joint in geometry.JOINTS:
        command = _dynamics(handle)
        _set_inertia(command, robot, joint, inertia)
        _set_friction(command, robot, joint, physics.friction)
        _run(handle, command)
    return robot


# Errors of the compiled loop (it returns one with the step it happened at).
_FAILURES = {1: "stepping the simulation", 2: "reading the robot's state",
             3: "reading the contact points", 4: f"more than {MAX_CONTACTS} contact points"}


def simulate(w: np.ndarray, physics: PhysicsConfig, record: np.ndarray) -> None:
    """Run the closed loop of ``simulation`` and fill ``record`` (T x 22: pose row, sensors).

    Raises:
        RuntimeError: if the engine refused a command (which names it and the step).
    """
    with _one_at_a_time:
        handle, robot, q_index, u_index = build(physics)
        failure, step = _closed_loop(handle, robot, w, sensors.parameters(physics),
                                     physics.touch_tolerance, physics.position_gain,
                                     physics.motor_force, q_index, u_index, record)
    if failure:
        raise RuntimeError(f"Bullet's C API failed {_FAILURES[failure]} at step {step}")


@numba.njit
def _closed_loop(handle: int, robot: int, w: np.ndarray, params: np.ndarray, tolerance: float,
                 position_gain: float, force: float, q_index: np.ndarray, u_index: np.ndarray,
                 record: np.ndarray) -> tuple[int, int]:
    """Each step: advance, read the pose row and the contacts, sense, command the hinges.

    The hinge targets are sent, as pybullet's ``setJointMotorControlArray`` sends them, only
    when they differ from the last ones sent (the motors keep their command). Returns
    (0, steps), or a failure code of ``_FAILURES`` and the step.
    """
    q_address = np.zeros(1, dtype=np.uint64)  # receives the engine's pointer to its q vector
    info = np.zeros(2, dtype=np.int64)  # b3ContactInformation: count, pointer to the points
    points = np.empty(MAX_CONTACTS * _CONTACT_SIZE // 8)
    point_ints = points.view(np.int32)
    motor_range, half_pi = params[sensors.MOTOR_RANGE], params[sensors.HALF_PI]
    row_bytes = record.shape[1] * 8
    sent = np.full(geometry.N_LEGS, np.nan)
    for t in range(record.shape[0]):
        if _status(_submit(handle, _step(handle))) != _STEP_DONE:
            return 1, t
        status = _submit(handle, _request_state(handle, robot))
        if _state(status, 0, 0, 0, 0, q_address.ctypes.data, 0, 0) != 1:
            return 2, t
        _memcpy(record.ctypes.data + t * row_bytes, q_address[0], kinematics.POSE_SIZE * 8)
        command = _request_contacts(handle)
        _filter_body_a(command, robot)
        if _status(_submit(handle, command)) != _CONTACTS_DONE:
            return 3, t
        _contacts(handle, info.ctypes.data)
        count = info[0] & 0xFFFFFFFF  # the int m_numContactPoints, then 4 bytes of padding
        if count > MAX_CONTACTS:
            return 4, t
        if count:
            _memcpy(points.ctypes.data, info[1], count * _CONTACT_SIZE)
        touching = 0
        for k in range(count):
            if points[k * 22 + 12] <= tolerance:  # m_contactDistance
                touching |= 1 << (point_ints[k * 44 + 3] + 1)  # m_linkIndexA; -1: the body
        pose = record[t, :kinematics.POSE_SIZE]
        readings = record[t, kinematics.POSE_SIZE:]
        sensors.read(pose, touching, params, readings)
        targets = controller.targets(w, readings, motor_range, half_pi)
        if (targets[0] != sent[0] or targets[1] != sent[1] or targets[2] != sent[2]
                or targets[3] != sent[3]):
            command = _motors(handle, robot, _POSITION_PD)
            for j in range(geometry.N_LEGS):
                _set_position(command, q_index[j], targets[j])
                _set_kp(command, u_index[j], position_gain)
                _set_velocity(command, u_index[j], 0.0)
                _set_kd(command, u_index[j], 1.0)
                _set_force(command, u_index[j], force)
                sent[j] = targets[j]
            _submit(handle, command)
    return 0, record.shape[0]
