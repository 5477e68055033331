"""A generation's evaluations, here or spread over worker processes: the same behaviours.

An evaluation is a pure function of the weights and the physics config (the world is rebuilt
for each), so where it runs cannot change its bytes. :class:`Evaluations` with ``jobs`` = 1
evaluates here; with ``jobs`` > 1 it hands each controller to the first of its ``jobs`` worker
processes that is free (:class:`repro.pool.Pool`: each with its own engine and compiled loop,
started on the first generation), so that a slow controller delays no other, and returns the
behaviours in row order. This process then only waits: it never compiles the physics loop,
so it holds the training, the clients and the server and not the engine too. The virtual
clock charges the evaluations' cost whatever the wall clock does.
"""

from __future__ import annotations

import time

import numpy as np

from repro import physics, pool
from repro.behavior import N_WEIGHTS, Behavior
from repro.config import PhysicsConfig
from repro.physics import simulation


def _timed(weights: np.ndarray, config: PhysicsConfig, poses: bool) -> tuple[list, float]:
    """Evaluate rows of weights (with their poses); and the CPU seconds it took here."""
    start = time.process_time()
    if poses:
        done = [simulation.evaluate_with_poses(w, config) for w in weights]
    else:
        done = physics.evaluate_many(weights, config)
    return done, time.process_time() - start


class Evaluations:
    """Evaluate controllers here (``jobs`` = 1) or in ``jobs`` worker processes.

    Attributes:
        jobs: how many processes evaluate.
        cpu_s: the CPU seconds spent evaluating so far, in whichever process.
        elsewhere_s: the part of ``cpu_s`` spent in worker processes.

    A context manager: leaving it stops the workers.
    """

    def __init__(self, jobs: int = 1):
        if jobs < 1:
            raise ValueError(f"jobs must be >= 1, got {jobs}")
        self.jobs = jobs
        self.cpu_s = self.elsewhere_s = 0.0
        self._workers = pool.Pool(jobs) if jobs > 1 else None

    def __call__(self, weights: np.ndarray, config: PhysicsConfig) -> list[Behavior]:
        """The behaviours of the rows of ``weights`` (k x 44), in row order."""
        return self._spread(weights, config, poses=False)

    def with_poses(self, weights: np.ndarray,
                   config: PhysicsConfig) -> list[tuple[Behavior, np.ndarray]]:
        """Each row's behaviour and pose rows (:func:`repro.physics.evaluate_with_poses`)."""
        return self._spread(weights, config, poses=True)

    def timed(self, config: PhysicsConfig, count: int = 4) -> tuple[float, float]:
        """Wall and CPU seconds per evaluation of ``count`` random controllers.

        Each process compiles its loop first (about 1.4 s, once per process), outside the
        timing; the wall time is that of the evaluations spread as a generation's are.
        """
        rng = np.random.default_rng(0)
        self(rng.uniform(-1.0, 1.0, size=(self.jobs, N_WEIGHTS)), config)  # one per process:
        # all are free at first, so each worker takes one
        cpu_before, start = self.cpu_s, time.perf_counter()
        self(rng.uniform(-1.0, 1.0, size=(count, N_WEIGHTS)), config)
        return (time.perf_counter() - start) / count, (self.cpu_s - cpu_before) / count

    def _spread(self, weights: np.ndarray, config: PhysicsConfig, *, poses: bool) -> list:
        if self._workers is None:
            done, cpu_s = _timed(weights, config, poses)
            self.cpu_s += cpu_s
            return done
        rows = np.asarray(weights)
        futures = [self._workers.submit(_timed, rows[k:k + 1], config, poses)
                   for k in range(len(rows))]
        done = []
        for future in futures:
            one, cpu_s = future.result()
            done += one
            self.cpu_s += cpu_s
            self.elsewhere_s += cpu_s
        return done

    def __enter__(self) -> Evaluations:
        return self

    def __exit__(self, kind: type[BaseException] | None, *rest: object) -> None:
        if self._workers is not None:
            self._workers.__exit__(kind, *rest)
