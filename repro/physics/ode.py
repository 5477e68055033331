"""The reference engine: the same robot and arena in the Open Dynamics Engine, the original's.

The original program (abernatskiy/tuie) simulated the robot in ODE; this module builds our robot
there, with the original's engine calls and parameters, behind the same
``evaluate(weights, physics) -> Behavior`` contract as the PyBullet loop, so that the two
engines can be held against each other (``physics.engine = "ode"``, profile ``ode``). libode's C
API is bound with ctypes (Debian's ``libode8``, double precision, checked at import).

What follows the original code (``M3.cpp``, ``object.cpp``, ``joint.cpp``, ``robot.cpp``):

- a world with gravity ``(0, 0, physics.gravity)``, a hash space, the ground plane z = 0 and a
  joint group for the contacts; ODE's default world ERP and CFM, no damping;
- each step: ``dSpaceCollide`` with a near callback, ``dWorldStep`` (the original's stepper,
  not ``dWorldQuickStep``), ``dJointGroupEmpty``; then the sensors are read and the motors set;
- the near callback skips pairs of robot parts and pairs of static geoms, asks ``dCollide`` for
  up to 10 contacts, marks the robot part as touching if there is one, and makes a contact joint
  for each with the surface ``dContactSoftERP | dContactSoftCFM | dContactApprox1 |
  dContactSlip1 | dContactSlip2``, mu ``physics.friction`` (50), slip 0.01 in both directions,
  and the soft constraint of a spring kp = 100 / dt with no damper (soft_erp = dt kp / (dt kp) =
  1, soft_cfm = 1 / (dt kp) = 0.01 at dt 0.05);
- each part a body whose mass is set from density 1 (``dMassSetBox`` for the body box,
  ``dMassSetSphere`` of the leg's radius for a leg capsule) and then scaled by ``dMassAdjust``
  to ``body_mass`` / ``leg_mass`` (1 each);
- a hinge per leg (no stops: the code comments them out), driven as a velocity servo: after
  each step ``dParamFMax = motor_force`` and ``dParamVel = ks (target - angle)`` with ks = 10
  (``2 x ROBOT_..._MOTOR_SPEED``); here ks = ``position_gain / dt``, the same 10. The motors are
  off (FMax 0) in the first step, before the first command.

What is ours (``geometry``): the geometry and placement of the parts, the hinges at the body's
corners about x, the barrier and the light cube as static boxes (geoms without a body, like the
original's "solid" objects), and the sensors: the pose row (body position, quaternion x, y, z,
w, the four hinge angles) goes through ``sensors.read`` exactly as in the PyBullet loop, so the
light and compass come from the same kinematics. Touch is the original's: a part touches in a
step when ``dCollide`` found a contact between it and anything but the robot in that step's
collision detection (ODE reports only points at depth >= 0, so ``touch_tolerance`` plays no
part). The hinge angle's sign is the kinematics' (a positive angle turns a leg about +x): the
leg is the hinge's first body, the body its second.

Determinism: every evaluation creates a new world, space and joint group and destroys them
after; ODE's random generator (not used by ``dWorldStep``) is reseeded anyway. Evaluations in a
process take turns (a lock), each thread having ODE's per-thread data allocated once.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import threading

import numpy as np

from repro.config import ConfigError, PhysicsConfig
from repro.physics import controller, geometry, kinematics, sensors

INSTALL_HINT = "install libode (Debian/Ubuntu: apt-get install libode8, or make ode)"
MAX_CONTACTS = 10  # per geom pair: the original's dCollide flags (N = 10)
SLIP = 0.01  # code: force-dependent slip in both friction directions
SPRING_DT = 100.0  # code: contact spring kp = 100 / dt, damper kd = 0
# Contact surface flags (ode/contact.h).
_SOFT_ERP, _SOFT_CFM, _SLIP1, _SLIP2, _APPROX1 = 0x008, 0x010, 0x100, 0x200, 0x7000
SURFACE_MODE = _SOFT_ERP | _SOFT_CFM | _APPROX1 | _SLIP1 | _SLIP2
_PARAM_VEL, _PARAM_FMAX = 2, 5  # dParamVel, dParamFMax (ode/common.h)
_ALLOCATE_ALL = 0xFFFFFFFF  # dAllocateMaskAll


class OdeUnavailable(ConfigError):
    """``engine = "ode"`` was asked for, but libode cannot be loaded or is not double precision."""


def _load() -> ctypes.CDLL:
    """libode, or :class:`OdeUnavailable` naming how to install it."""
    for name in ("libode.so.8", ctypes.util.find_library("ode")):
        if name:
            try:
                return ctypes.CDLL(name)
            except OSError:
                continue
    raise OdeUnavailable(f"physics.engine = 'ode' needs the ODE library, which is not installed: "
                         f"{INSTALL_HINT}")


_LIB = _load()
_P, _D, _I = ctypes.c_void_p, ctypes.c_double, ctypes.c_int
_V = ctypes.POINTER(ctypes.c_double)


def _bind(name: str, restype, *argtypes) -> ctypes._CFuncPtr:
    function = getattr(_LIB, name)
    function.restype, function.argtypes = restype, list(argtypes)
    return function


class _SurfaceParameters(ctypes.Structure):
    _fields_ = [("mode", _I), ("mu", _D), ("mu2", _D), ("rho", _D), ("rho2", _D), ("rhoN", _D),
                ("bounce", _D), ("bounce_vel", _D), ("soft_erp", _D), ("soft_cfm", _D),
                ("motion1", _D), ("motion2", _D), ("motionN", _D), ("slip1", _D), ("slip2", _D)]


class _ContactGeom(ctypes.Structure):
    _fields_ = [("pos", _D * 4), ("normal", _D * 4), ("depth", _D), ("g1", _P), ("g2", _P),
                ("side1", _I), ("side2", _I)]


class _Contact(ctypes.Structure):
    _fields_ = [("surface", _SurfaceParameters), ("geom", _ContactGeom), ("fdir1", _D * 4)]


# dContact of ODE >= 0.14 in double precision (the surface has the rolling-friction fields).
if ctypes.sizeof(_Contact) != 248:
    raise ImportError(f"dContact binds as {ctypes.sizeof(_Contact)} bytes, not 248")
_NEAR = ctypes.CFUNCTYPE(None, _P, _P, _P)  # dNearCallback(void *data, dGeomID o1, dGeomID o2)

_init = _bind("dInitODE2", _I, ctypes.c_uint)
_allocate = _bind("dAllocateODEDataForThread", _I, ctypes.c_uint)
_check = _bind("dCheckConfiguration", _I, ctypes.c_char_p)
_seed = _bind("dRandSetSeed", None, ctypes.c_ulong)
_world_create = _bind("dWorldCreate", _P)
_world_destroy = _bind("dWorldDestroy", None, _P)
_world_gravity = _bind("dWorldSetGravity", None, _P, _D, _D, _D)
_world_step = _bind("dWorldStep", _I, _P, _D)
_hash_space = _bind("dHashSpaceCreate", _P, _P)
_space_destroy = _bind("dSpaceDestroy", None, _P)
_space_collide = _bind("dSpaceCollide", None, _P, _P, _NEAR)
_group_create = _bind("dJointGroupCreate", _P, _I)
_group_destroy = _bind("dJointGroupDestroy", None, _P)
_group_empty = _bind("dJointGroupEmpty", None, _P)
_plane = _bind("dCreatePlane", _P, _P, _D, _D, _D, _D)
_box = _bind("dCreateBox", _P, _P, _D, _D, _D)
_capsule = _bind("dCreateCapsule", _P, _P, _D, _D)
_geom_position = _bind("dGeomSetPosition", None, _P, _D, _D, _D)
_geom_set_body = _bind("dGeomSetBody", None, _P, _P)
_geom_body = _bind("dGeomGetBody", _P, _P)
_collide = _bind("dCollide", _I, _P, _P, _I, ctypes.POINTER(_ContactGeom), _I)
_body_create = _bind("dBodyCreate", _P, _P)
_body_position = _bind("dBodySetPosition", None, _P, _D, _D, _D)
_body_mass = _bind("dBodySetMass", None, _P, _P)
_get_position = _bind("dBodyGetPosition", _V, _P)
_get_quaternion = _bind("dBodyGetQuaternion", _V, _P)
_mass_box = _bind("dMassSetBox", None, _P, _D, _D, _D, _D)
_mass_sphere = _bind("dMassSetSphere", None, _P, _D, _D)
_mass_adjust = _bind("dMassAdjust", None, _P, _D)
_hinge = _bind("dJointCreateHinge", _P, _P, _P)
_contact_joint = _bind("dJointCreateContact", _P, _P, _P, ctypes.POINTER(_Contact))
_attach = _bind("dJointAttach", None, _P, _P, _P)
_hinge_anchor = _bind("dJointSetHingeAnchor", None, _P, _D, _D, _D)
_hinge_axis = _bind("dJointSetHingeAxis", None, _P, _D, _D, _D)
_hinge_param = _bind("dJointSetHingeParam", None, _P, _I, _D)
_hinge_angle = _bind("dJointGetHingeAngle", _D, _P)

if not _init(0):
    raise OdeUnavailable(f"libode did not initialise (dInitODE2 failed): {INSTALL_HINT}")
if not _check(b"ODE_double_precision"):
    raise OdeUnavailable(f"this libode is built in single precision; the ODE engine needs a "
                         f"double-precision build: {INSTALL_HINT}")

_one_at_a_time = threading.Lock()
_thread = threading.local()
_MASS_SIZE = 136  # sizeof(dMass): mass, dVector3 c, dMatrix3 I


class _Robot:
    """One evaluation's ODE world: the handles and the near callback's state."""

    def __init__(self, physics: PhysicsConfig) -> None:
        self.world = _world_create()
        self.space = _hash_space(None)
        self.group = _group_create(0)
        _world_gravity(self.world, 0.0, 0.0, physics.gravity)
        kp = SPRING_DT / physics.dt
        self.contacts = (_Contact * MAX_CONTACTS)()
        for contact in self.contacts:
            surface = contact.surface
            surface.mode, surface.mu = SURFACE_MODE, physics.friction
            surface.slip1 = surface.slip2 = SLIP
            surface.soft_erp = physics.dt * kp / (physics.dt * kp)
            surface.soft_cfm = 1.0 / (physics.dt * kp)
        _plane(self.space, 0.0, 0.0, 1.0, 0.0)
        for half, centre in geometry.boxes(physics):
            _geom_position(_box(self.space, *(2.0 * h for h in half)), *centre)
        self.bodies, self.part_of = self._build_parts(physics)
        self.hinges = self._build_hinges(physics)
        self.touching = 0
        self.near = _NEAR(self._near)

    def _build_parts(self, physics: PhysicsConfig) -> tuple[list[int], dict[int, int]]:
        """The body box and the four leg capsules, standing at rest at ``start_xy``."""
        x0, y0 = physics.start_xy
        z0 = geometry.body_height(physics)
        mass = ctypes.create_string_buffer(_MASS_SIZE)
        bodies, part_of = [], {}
        body = _body_create(self.world)
        _body_position(body, x0, y0, z0)
        _mass_box(mass, 1.0, *physics.body_size)
        _mass_adjust(mass, physics.body_mass)
        _body_mass(body, mass)
        geom = _box(self.space, *physics.body_size)
        _geom_set_body(geom, body)
        bodies.append(body)
        part_of[geom] = 0
        drop = geometry.leg_centre(physics)[2]
        for leg, (hx, hy) in enumerate(geometry.hinge_offsets(physics)):
            body = _body_create(self.world)
            _body_position(body, x0 + hx, y0 + hy, z0 + drop)
            ctypes.memset(mass, 0, _MASS_SIZE)
            _mass_sphere(mass, 1.0, physics.leg_radius)
            _mass_adjust(mass, physics.leg_mass)
            _body_mass(body, mass)
            geom = _capsule(self.space, physics.leg_radius, physics.leg_length)
            _geom_set_body(geom, body)
            bodies.append(body)
            part_of[geom] = 1 + leg
        return bodies, part_of

    def _build_hinges(self, physics: PhysicsConfig) -> list[int]:
        """A hinge about x at each of the body's corners (leg first: the kinematics' sign)."""
        x0, y0 = physics.start_xy
        z0 = geometry.body_height(physics)
        hinges = []
        for leg, (hx, hy) in enumerate(geometry.hinge_offsets(physics)):
            hinge = _hinge(self.world, None)
            _attach(hinge, self.bodies[1 + leg], self.bodies[0])
            _hinge_anchor(hinge, x0 + hx, y0 + hy, z0)
            _hinge_axis(hinge, 1.0, 0.0, 0.0)
            hinges.append(hinge)
        return hinges

    def _near(self, _data: int | None, o1: int, o2: int) -> None:
        """The near callback: contacts between a robot part and a static geom."""
        part1, part2 = self.part_of.get(o1, -1), self.part_of.get(o2, -1)
        if (part1 >= 0) == (part2 >= 0):
            return  # two robot parts, or two static geoms
        n = _collide(o1, o2, MAX_CONTACTS, ctypes.byref(self.contacts[0].geom),
                     ctypes.sizeof(_Contact))
        if n <= 0:
            return
        self.touching |= 1 << max(part1, part2)
        for k in range(n):
            contact = self.contacts[k]
            joint = _contact_joint(self.world, self.group, ctypes.byref(contact))
            _attach(joint, _geom_body(contact.geom.g1), _geom_body(contact.geom.g2))

    def step(self, dt: float) -> int:
        """Collide, step and empty the contacts; returns the parts that touched (bit mask)."""
        self.touching = 0
        _space_collide(self.space, None, self.near)
        if not _world_step(self.world, dt):
            raise RuntimeError("ODE's dWorldStep failed (out of memory)")
        _group_empty(self.group)
        return self.touching

    def pose(self, out: np.ndarray) -> None:
        """Write the pose row (body position, quaternion x, y, z, w, hinge angles) into ``out``."""
        p = _get_position(self.bodies[0])
        q = _get_quaternion(self.bodies[0])
        out[0], out[1], out[2] = p[0], p[1], p[2]
        out[3], out[4], out[5], out[6] = q[1], q[2], q[3], q[0]
        for j, hinge in enumerate(self.hinges):
            out[7 + j] = _hinge_angle(hinge)

    def command(self, targets: tuple[float, ...], angles: np.ndarray, gain: float,
                force: float) -> None:
        """The original's velocity servo: FMax ``force``, Vel ``gain x (target - angle)``."""
        for hinge, target, angle in zip(self.hinges, targets, angles, strict=True):
            _hinge_param(hinge, _PARAM_FMAX, force)
            _hinge_param(hinge, _PARAM_VEL, gain * (target - angle))

    def destroy(self) -> None:
        """Free the world (bodies, joints), the space (geoms) and the contact group."""
        _group_destroy(self.group)
        _space_destroy(self.space)
        _world_destroy(self.world)


def simulate(w: np.ndarray, physics: PhysicsConfig, record: np.ndarray) -> None:
    """Run the closed loop of ``simulation`` in ODE and fill ``record`` (T x 22: pose, sensors).

    Args:
        w: the 11 x 4 weight matrix (``controller.as_matrix``).
        physics: the world's parameters.
        record: T x 22, receives each step's pose row then its 11 readings.
    """
    params = sensors.parameters(physics)
    motor_range, half_pi = params[sensors.MOTOR_RANGE], params[sensors.HALF_PI]
    gain = physics.position_gain / physics.dt
    with _one_at_a_time:
        if not getattr(_thread, "ready", False):
            _allocate(_ALLOCATE_ALL)
            _thread.ready = True
        _seed(0)
        robot = _Robot(physics)
        try:
            for t in range(record.shape[0]):
                touching = robot.step(physics.dt)
                pose = record[t, :kinematics.POSE_SIZE]
                readings = record[t, kinematics.POSE_SIZE:]
                robot.pose(pose)
                sensors.read(pose, touching, params, readings)
                robot.command(controller.targets(w, readings, motor_range, half_pi), pose[7:],
                              gain, physics.motor_force)
        finally:
            robot.destroy()
