"""The test problem's physics (paper 3.2): a PyBullet quadruped, a barrier and a light.

- ``geometry``: the robot's and the arena's dimensions (ground, barrier, light cube, robot).
- ``reference_world``: the world built with pybullet's Python API, the readable reference the
  tests replay against (not used by runs).
- ``bullet``: the same world and the closed loop through Bullet's C API, compiled with numba.
- ``ode``: the same robot in the Open Dynamics Engine, the original's (``physics.engine = "ode"``),
  loaded only when asked for: the reference to hold the PyBullet robot against.
- ``kinematics``: the five parts' positions from the body's pose and the hinge angles.
- ``sensors``: the 11 readings (light and touch per part, compass); :func:`goal_light`.
- ``controller``: the 44-weight single-layer network and its weight layout.
- ``simulation``: the closed loop; :func:`evaluate` and :func:`evaluate_many` return
  :class:`repro.behavior.Behavior`, bitwise reproducible.

The top-view figure of trajectories is :func:`repro.stats.topview.plot_topview`.
"""

from repro.physics.engine import pybullet  # noqa: F401  (first: keeps stderr clean)
from repro.physics.sensors import goal_light
from repro.physics.simulation import evaluate, evaluate_many, evaluate_with_poses

__all__ = ["evaluate", "evaluate_many", "evaluate_with_poses", "goal_light"]

