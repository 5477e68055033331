import numpy as np
import pytest

from repro.algo.afpo import (
    N_WEIGHTS,
    Population,
    next_generation,
    pareto_front,
    random_population,
)
from repro.config import EvolutionConfig


def front(fitness, ages, ids=None):
    ids = np.arange(len(fitness)) if ids is None else ids
    return pareto_front(fitness=np.array(fitness, float), ages=np.array(ages),
                        ids=np.array(ids)).tolist()


def config(n, scale=1.0):
    return EvolutionConfig(population=n, init_range=1.0, mutation_scale=scale)


def test_dominance_rules():
    assert front([1.0, 2.0], [3, 3]) == [False, True]  # fitter, same age
    assert front([1.0, 1.0], [3, 2]) == [False, True]  # as fit, younger
    assert front([1.0, 2.0], [3, 2]) == [False, True]  # fitter and younger
    assert front([1.0, 2.0], [2, 3]) == [True, True]  # fitter but older: a trade-off
    assert front([1.0, 1.0], [2, 2], [8, 5]) == [True, False]  # full tie: the lower id loses
    assert front([1.0, 1.0, 1.0], [2, 2, 2], [4, 9, 6]) == [False, True, False]


def test_random_population():
    pop = random_population(size=5, init_range=0.5, rng=np.random.default_rng(0), first_id=7)
    assert pop.ids.tolist() == [7, 8, 9, 10, 11] and (pop.ages == 0).all()
    assert pop.weights.shape == (5, N_WEIGHTS) and np.abs(pop.weights).max() <= 0.5
    assert not pop.weights.flags.writeable


def step(pop, fitness, seed=0, scale=1.0, next_id=100):
    return next_generation(pop, fitness=np.asarray(fitness, float),
                           rng=np.random.default_rng(seed), config=config(pop.size, scale),
                           next_id=next_id)


def test_next_generation_invariants():
    rng = np.random.default_rng(1)
    pop = Population(ids=np.arange(30), weights=rng.normal(size=(30, N_WEIGHTS)),
                     ages=rng.integers(0, 6, size=30))
    fitness = rng.uniform(size=30)
    mask = pareto_front(fitness=fitness, ages=pop.ages, ids=pop.ids)
    new, next_id = step(pop, fitness)
    assert new.size == 30
    n_front = int(mask.sum())
    assert n_front < 30
    # the front survives with its ids, weights and ages + 1, best first
    survivors = pop.ids[mask][np.argsort(-fitness[mask], kind="stable")]
    assert new.ids[:n_front].tolist() == survivors.tolist()
    assert (new.ages[:n_front] == pop.ages[survivors] + 1).all()
    assert np.array_equal(new.weights[:n_front], pop.weights[survivors])
    # the rest are fresh ids; exactly one newcomer of age 0, in the last slot
    assert new.ids[n_front:].tolist() == list(range(100, 100 + 30 - n_front))
    assert next_id == 100 + 30 - n_front
    assert (new.ages == 0).sum() == 1 and new.ages[-1] == 0
    # children inherit a survivor's (incremented) age
    assert set(new.ages[n_front:-1].tolist()) <= set(new.ages[:n_front].tolist())


def test_children_are_copies_with_noise_scaled_by_age():
    weights = np.zeros((30, N_WEIGHTS))
    ages = np.full(30, 9)
    fitness = np.zeros(30)
    fitness[4] = 1.0  # the only non-dominated controller (all share age 9)
    pop = Population(ids=np.arange(30), weights=weights, ages=ages)
    new, _ = step(pop, fitness, scale=1.0)
    assert new.ids[0] == 4 and (new.ages[1:-1] == 10).all()
    noise = new.weights[1:-1]  # 28 children of the single parent, N(0, 1) / 10
    assert abs(noise.std() - 0.1) < 0.01 and abs(noise.mean()) < 0.01
    copies, _ = step(pop, fitness, scale=0.0)
    assert (copies.weights[1:-1] == 0.0).all()


def test_whole_population_on_the_front():
    # fitness rises with age: nobody dominates anybody
    pop = Population(ids=np.arange(4), weights=np.zeros((4, N_WEIGHTS)), ages=np.arange(4))
    new, next_id = step(pop, [0.1, 0.2, 0.3, 0.4], next_id=4)
    assert new.ids.tolist() == [3, 2, 1, 4]  # the least fit survivor gives way to the newcomer
    assert new.ages.tolist() == [4, 3, 2, 0] and next_id == 5


def test_seeded_runs_reproduce_and_seeds_differ():
    def run(seed):
        rng = np.random.default_rng(seed)
        pop = random_population(size=10, init_range=1.0, rng=rng, first_id=0)
        next_id = 10
        for _ in range(5):
            fitness = -np.abs(pop.weights[:, 0])
            pop, next_id = next_generation(pop, fitness=fitness, rng=rng, config=config(10),
                                           next_id=next_id)
        return pop
    a, b, c = run(3), run(3), run(4)
    assert np.array_equal(a.weights, b.weights) and np.array_equal(a.ids, b.ids)
    assert not np.array_equal(a.weights, c.weights)


def test_malformed_populations():
    with pytest.raises(ValueError, match="weights"):
        Population(ids=np.arange(2), weights=np.zeros((2, 43)), ages=np.zeros(2))
    with pytest.raises(ValueError, match="unique"):
        Population(ids=[1, 1], weights=np.zeros((2, N_WEIGHTS)), ages=np.zeros(2))
    with pytest.raises(ValueError, match="NaN"):
        Population(ids=[1, 2], weights=np.full((2, N_WEIGHTS), np.nan), ages=np.zeros(2))
    pop = Population(ids=[1, 2], weights=np.zeros((2, N_WEIGHTS)), ages=np.zeros(2))
    with pytest.raises(ValueError, match="NaN"):
        step(pop, [np.nan, 1.0])
    with pytest.raises(ValueError, match="equal-length"):
        step(pop, [1.0, 1.0, 1.0])
    with pytest.raises(ValueError, match="config says"):
        next_generation(pop, fitness=np.ones(2), rng=np.random.default_rng(0), config=config(3),
                        next_id=3)
