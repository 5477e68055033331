"""The test problem's physics (paper 3.2): a PyBullet quadruped, a barrier and a light.

- ``world``: the world of one evaluation (ground, barrier, light cube, robot), rebuilt each time,
  built with pybullet's Python API (the reference the tests compare against).
- ``bullet``: the same world and the closed loop through Bullet's C API, compiled with numba.
- ``ode``: the same robot in the Open Dynamics Engine, the original's (``physics.engine = "ode"``),
  loaded only when asked for: the reference to hold the PyBullet robot against.
- ``kinematics``: the five parts' positions from the body's pose and the hinge angles.
- ``sensors``: the 11 readings (light and touch per part, compass); :func:`goal_light`.
- ``controller``: the 44-weight single-layer network and its weight layout.
- ``simulation``: the closed loop; :func:`evaluate` and :func:`evaluate_many` return
  :class:`repro.behavior.Behavior`, bitwise reproducible.
- ``topview``: :func:`plot_topview`, a top-view PNG of trajectories (imported on first use, so
  that the physics does not load matplotlib).
"""

from repro.physics.engine import pybullet  # noqa: F401  (first: keeps stderr clean)
from repro.physics.sensors import goal_light
from repro.physics.simulation import evaluate, evaluate_many, evaluate_with_poses

__all__ = ["evaluate", "evaluate_many", "evaluate_with_poses", "goal_light", "plot_topview"]


def __getattr__(name: str):
    """``plot_topview`` from ``topview``, imported (with matplotlib) when first asked for."""
    if name == "plot_topview":
        from repro.physics.topview import plot_topview

        return plot_topview
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
