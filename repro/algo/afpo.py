"""Age-Fitness Pareto Optimization: one generation step on ids, weights and ages (paper 3.3.1).

The step is the original code's (``OPTIMIZER::Generation_Create_Next``): find the Pareto front
on (fitness, age); add 1 to every age; order the population non-dominated first, each group by
fitness (best first, a stable order for ties); delete the dominated; fill the empty slots with
mutated copies of uniformly chosen non-dominated parents (a child inherits its parent's age and
every weight gets ``N(0, 1) * mutation_scale / age``); and put a new random genome of age 0 in
the last slot. If the whole population is non-dominated, the last slot's (the least fit
survivor) gives way to the random genome, as in the code. Random draws, in order: the
parents' indices, the mutation noise, the random genome's weights.

With ``evolution.weight_decimals = d >= 0`` (the original's ``RoundToDecimalPlace(6)``) every
weight is cut to d decimals toward zero (``int(w 10^d) / 10^d``) where the code cut it: when a
genome is created at random, when a parent is copied into a child, and after its mutation.

Evaluation contract: a survivor keeps its id (and so its evaluation); every child and the
random genome get fresh ids counting up from ``next_id``. The caller evaluates exactly the ids
it has not evaluated before and passes the fitness of the whole population, in its order.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from repro.behavior import N_WEIGHTS
from repro.config import EvolutionConfig


@dataclass(frozen=True, eq=False)
class Population:
    """A population of controllers, row k of each array describing controller k.

    Attributes:
        ids: int64 (N,), unique controller ids.
        weights: float64 (N, 44), the controllers' synaptic weights.
        ages: int64 (N,), generations each lineage has spent in the population.

    """

    ids: np.ndarray
    weights: np.ndarray
    ages: np.ndarray

    def __post_init__(self) -> None:
        ids = np.array(self.ids, dtype=np.int64)
        weights = np.array(self.weights, dtype=np.float64)
        ages = np.array(self.ages, dtype=np.int64)
        n = ids.shape[0] if ids.ndim == 1 else -1
        if n < 1 or weights.shape != (n, N_WEIGHTS) or ages.shape != (n,):
            raise ValueError(f"Population needs ids (N,), weights (N, {N_WEIGHTS}), ages (N,); "
                             f"got {ids.shape}, {weights.shape}, {ages.shape}")
        if np.unique(ids).size != n:
            raise ValueError("Population ids must be unique")
        if not np.isfinite(weights).all():
            raise ValueError("Population weights hold NaN or infinite values")
        if (ages < 0).any():
            raise ValueError("Population ages must be >= 0")
        for name, value in (("ids", ids), ("weights", weights), ("ages", ages)):
            value.setflags(write=False)
            object.__setattr__(self, name, value)

    @property
    def size(self) -> int:
        """N, the number of controllers."""
        return int(self.ids.shape[0])


def truncate(weights: np.ndarray, decimals: int) -> np.ndarray:
    """Weights cut to ``decimals`` decimals toward zero, as the original did; as they are if < 0."""
    if decimals < 0:
        return weights
    scale = 10.0 ** decimals
    return np.trunc(weights * scale) / scale


def random_population(*, size: int, init_range: float, rng: np.random.Generator,
                      first_id: int, decimals: int = -1) -> Population:
    """``size`` random controllers of age 0, weights uniform in [-init_range, init_range].

    Args:
        size: N, at least 1.
        init_range: half-width of the uniform weight distribution.
        rng: the evolution stream.
        first_id: the first controller's id; the others follow consecutively.
        decimals: cut every weight to this many decimals (:func:`truncate`); -1: off.

    Returns:
        The population, ids ``first_id .. first_id + size - 1``.

    """
    if size < 1:
        raise ValueError(f"population size must be >= 1, got {size}")
    weights = truncate(rng.uniform(-init_range, init_range, size=(size, N_WEIGHTS)), decimals)
    return Population(ids=np.arange(first_id, first_id + size), weights=weights,
                      ages=np.zeros(size, dtype=np.int64))


def _check_columns(fitness: np.ndarray, ages: np.ndarray, ids: np.ndarray) -> tuple:
    fitness = np.asarray(fitness, dtype=np.float64)
    ages = np.asarray(ages, dtype=np.int64)
    ids = np.asarray(ids, dtype=np.int64)
    if fitness.ndim != 1 or ages.shape != fitness.shape or ids.shape != fitness.shape:
        raise ValueError(f"fitness, ages and ids must be equal-length vectors, got "
                         f"{fitness.shape}, {ages.shape}, {ids.shape}")
    if not np.isfinite(fitness).all():
        raise ValueError("fitness holds NaN or infinite values")
    return fitness, ages, ids


def pareto_front(*, fitness: np.ndarray, ages: np.ndarray, ids: np.ndarray) -> np.ndarray:
    """Mark the non-dominated controllers on (fitness: higher better, age: lower better).

    A is dominated by B if B is at least as fit and no older, and strictly better in one of
    them; if A and B have equal fitness and equal age, the one with the lower id is dominated
    (the newer genome wins), as in the original code (``Is_Dominated_By``).

    Args:
        fitness: (N,) selection fitness ``fu * sigma``.
        ages: (N,) ages.
        ids: (N,) controller ids.

    Returns:
        A bool mask (N,), True where the controller is non-dominated.

    """
    return ~dominance(fitness=fitness, ages=ages, ids=ids).any(axis=1)


def dominance(*, fitness: np.ndarray, ages: np.ndarray, ids: np.ndarray) -> np.ndarray:
    """The (N, N) bool matrix of :func:`pareto_front`'s rule: ``[a, b]`` if b dominates a."""
    fitness, ages, ids = _check_columns(fitness, ages, ids)
    fa, fb = fitness[:, None], fitness[None, :]  # row: A, column: B
    aa, ab = ages[:, None], ages[None, :]
    better = (fb >= fa) & (ab <= aa) & ((fb > fa) | (ab < aa))
    tie = (fb == fa) & (ab == aa) & (ids[:, None] < ids[None, :])
    return better | tie


def next_generation(population: Population, *, fitness: np.ndarray, rng: np.random.Generator,
                    config: EvolutionConfig, next_id: int) -> tuple[Population, int]:
    """One AFPO step, exactly the original code's (see the module docstring).

    Args:
        population: the current, fully evaluated population.
        fitness: (N,) its selection fitness ``fu * sigma``, in population order.
        rng: the evolution stream (parent choice, mutations, the random genome).
        config: population size, the random genome's weight range and the mutation scale.
        next_id: the first unused controller id.

    Returns:
        The next population (size ``config.population``) and the next unused id.

    """
    n = config.population
    if population.size != n:
        raise ValueError(f"population has {population.size} controllers, config says {n}")
    fitness, ages, ids = _check_columns(fitness, population.ages, population.ids)
    front = pareto_front(fitness=fitness, ages=ages, ids=ids)
    ages = ages + 1
    # Non-dominated first, each group best first; stable, like the code's bubble sort.
    order = np.lexsort((-fitness, ~front))
    parents = order[: min(int(front.sum()), n - 1)]
    n_children = n - 1 - parents.size
    choice = parents[rng.integers(0, parents.size, size=n_children)]
    child_ages = ages[choice]
    noise = rng.standard_normal((n_children, N_WEIGHTS))
    d = config.weight_decimals
    copies = truncate(population.weights[choice], d)
    children = truncate(copies + noise * (config.mutation_scale / child_ages[:, None]), d)
    newcomer = truncate(rng.uniform(-config.init_range, config.init_range, size=(1, N_WEIGHTS)), d)
    new_ids = np.arange(next_id, next_id + n_children + 1)
    result = Population(
        ids=np.concatenate([ids[parents], new_ids]),
        weights=np.concatenate([population.weights[parents], children, newcomer]),
        ages=np.concatenate([ages[parents], child_ages, [0]]))
    return result, next_id + n_children + 1
