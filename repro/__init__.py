"""repro: a seeded, deterministic reproduction of crowd-guided robot evolution.

Bernatskiy, Hornby & Bongard (ALife 2014), section 3: Age-Fitness Pareto Optimization of a
quadruped's controllers, guided by one or two surrogate users' pairwise preferences, on a SimPy
clock over real PyBullet physics. A run is a pure function of (config, seed).
"""

__version__ = "0.2.0"
