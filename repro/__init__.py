"""repro: a seeded, deterministic reproduction of crowd-guided robot evolution.

Bernatskiy, Hornby & Bongard (ALife 2014), section 3: Age-Fitness Pareto Optimization of a
quadruped's controllers, guided by one or two surrogate users' pairwise preferences, on a SimPy
clock over real PyBullet physics. A run is a pure function of (config, seed).

The Python API (:mod:`repro.api`, docs/api.md): :func:`run`, :func:`read_run`, :func:`replay`,
:func:`table1`, :func:`sweep` and :func:`load_results`, tables out as pandas DataFrames::

    import repro
    one = repro.run(profile="paper", condition="allied", seed=17)
    one.generations.plot(x="time_s", y="best_fu")
    saved = repro.load_results("results")

They are imported at first use, so that ``import repro`` (every command and worker process)
loads neither pandas nor the physics.
"""

import importlib

__version__ = "0.2.0"
API = ("run", "read_run", "replay", "table1", "sweep", "load_results", "configure",
       "RunResult", "Replay")
__all__ = [*API, "__version__"]


def __getattr__(name: str) -> object:
    """Each name of the API from :mod:`repro.api` at first use (PEP 562)."""
    if name not in API:
        raise AttributeError(f"module 'repro' has no attribute {name!r}")
    return getattr(importlib.import_module("repro.api"), name)
