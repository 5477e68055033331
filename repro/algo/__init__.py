"""The algorithm of paper section 3.3, on plain arrays: it sees ``Behavior`` data, never physics.

- :mod:`~repro.algo.fitness`: unscaled fitness fu (eq. 2) and ``f = fu * sigma`` (eq. 1).
- :mod:`~repro.algo.afpo`: Age-Fitness Pareto Optimization, one generation at a time.
- :mod:`~repro.algo.preferences`: each user's preference table with binary-search insertion
  and transitive inference, and which controllers the users are shown.
- :mod:`~repro.algo.models`: the 12-12-1 user models and their backprop training (numba).
- :mod:`~repro.algo.portable`: their training and prediction in portable arithmetic, on
  :mod:`~repro.algo.arith`'s exp (the same bits on every machine).
- :mod:`~repro.algo.score`: each model's score over the population and the coordinated score.
- :mod:`~repro.algo.surrogates`: a user as a criterion (``margin(a, b)``), the rightmost and
  leftmost surrogate users two of them.
- :mod:`~repro.algo.teachers`: how a surrogate answers, one class a kind of teacher.
- :mod:`~repro.algo.features`: what a user model sees of a controller, one set a kind.

Every random draw comes from a ``numpy.random.Generator`` passed in; nothing here keeps global
random state, imports SimPy or imports PyBullet.
"""

from repro.algo.afpo import Population, next_generation, pareto_front, random_population
from repro.algo.fitness import scaled_fitness, unscaled_fitness
from repro.algo.models import ModelParams, TrainResult, predict, sweep_cap, train_model
from repro.algo.preferences import UserTable, first_pairs, pick_newcomer
from repro.algo.score import coordinate, model_scores
from repro.algo.surrogates import Surrogate

__all__ = [
    "ModelParams",
    "Population",
    "Surrogate",
    "TrainResult",
    "UserTable",
    "coordinate",
    "first_pairs",
    "model_scores",
    "next_generation",
    "pareto_front",
    "pick_newcomer",
    "predict",
    "random_population",
    "scaled_fitness",
    "sweep_cap",
    "train_model",
    "unscaled_fitness",
]
