"""The coordinated score sigma: each model's score over the population, then rules 1-3 (3.3.4).

Index convention: a model's prediction table over the population is ``Q[j, i]`` = the
predicted probability that controller j is preferred to controller i (the network fed j's
features first), the convention of the preference tables. A model's score of controller j is
``sigma_k(j) = mean_i Q[j, i]`` over all N controllers (i = j included, as the paper's sum over
all 30): the mean predicted probability that j is preferred to the others. The paper's
equation (4) sums a column; read literally with its P convention, that would make a high score
mean "disliked", the opposite of the text around it.

Coordination (paper 3.3.4, edge cases as in the code's ``TAUS::score``):

- no model yet: ``initial`` (0.5) for every controller, rule ``"none"``;
- one individual model (the other user has none yet): its score, ``"u0"`` or ``"u1"``, whether
  or not a collective model exists (rule 1: it was trained on that one user's table only);
- both individual models: the collective's score ``"coll"`` if ``eps_C < eps_0`` and
  ``eps_C < eps_1`` (rule 2), otherwise ``max(sigma_0, sigma_1)``, ``"indiv"`` (rule 3);
- a collective model alone (the server never makes one): its score, ``"coll"``.

With a crowd of n users (``clients.users``) the same rules read over all of them: one user's
model alone gives its score; two or more, the collective's if its error is below every one of
theirs, else their elementwise maximum (:func:`coordinate`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from repro import kinds
from repro.algo import arith
from repro.algo.models import ModelParams, predict
from repro.algo.surrogates import Criterion
from repro.behavior import Behavior
from repro.config import ScoreConfig


def pair_predictions(params: ModelParams, features: np.ndarray) -> np.ndarray:
    """One model's prediction table over the population, vectorised over all N^2 pairs.

    Args:
        params: the model.
        features: (N, F) the population's user-model features, F the model's inputs / 2.

    Returns:
        (N, N) ``Q[j, i]``, the predicted probability that j is preferred to i.

    Raises:
        ValueError: if features are not N x F with N >= 1, or not finite.

    """
    features = np.asarray(features, dtype=np.float64)
    width = params.inputs // 2
    if features.ndim != 2 or features.shape[1] != width or features.shape[0] == 0:
        raise ValueError(f"features must be N x {width} with N >= 1, got {features.shape}")
    if not np.isfinite(features).all():
        raise ValueError("features hold NaN or infinite values")
    n = features.shape[0]
    pairs = np.concatenate([np.broadcast_to(features[:, None, :], (n, n, width)),
                            np.broadcast_to(features[None, :, :], (n, n, width))], axis=2)
    return predict(params, pairs)  # Q[j, i], j first in the pair


def model_scores(params: ModelParams, features: np.ndarray) -> np.ndarray:
    """One model's score of each controller: ``sigma_k(j) = mean_i Q[j, i]``, each in (0, 1).

    Args and errors as :func:`pair_predictions`.
    """
    return pair_predictions(params, features).mean(axis=1)


def oracle_scores(margins: np.ndarray) -> np.ndarray:
    """A perfect model's score: the share of the population its user prefers j to.

    ``sigma(j) = mean_i S[j, i]`` with ``S[j, i]`` 1 if the user prefers j to i, 0.5 for a
    margin of 0 (i = j included, as in :func:`model_scores`), else 0.

    Args:
        margins: (N, N) ``M[j, i]``, the user's margin of j over i
            (:meth:`repro.algo.surrogates.Criterion.margins`).
    """
    return (0.5 + 0.5 * np.sign(margins)).mean(axis=1)


def graded_oracle_scores(margins: np.ndarray, *, scale: float) -> np.ndarray:
    """A perfect model that is graded: ``sigma(j) = mean_i sigmoid(M[j, i] / scale)``.

    ``M[j, i]`` is the user's margin of j over i (for a rightmost user ``x_j - x_i``, for a
    leftmost one its negative); i = j included (0.5). The original's sigma is a sum of the
    network's sigmoid outputs, which are graded, not a share of hard wins: a rival a little
    further along gains a little, not a whole rank. Portable: the exponential is
    :func:`repro.algo.arith.exp_array` and the mean sums the columns in order.
    """
    if not scale > 0:
        raise ValueError(f"the graded oracle's scale must be > 0, got {scale!r}")
    p = 1.0 / (1.0 + arith.exp_array(-(margins / scale)))
    total = np.zeros(len(p))
    for column in p.T:
        total += column
    return total / len(p)


def source_scores(config: ScoreConfig, *, predictions: Mapping[str, np.ndarray],
                  behaviors: Sequence[Behavior],
                  criteria: Sequence[Criterion]) -> dict[str, np.ndarray | None]:
    """Each existing model's scores of the population, by ``score.source`` (:data:`SOURCES`).

    ``"models"``: what each model predicts (``mean_i Q[j, i]``); ``"oracle"`` and
    ``"graded_oracle"``: what a perfect model of its user would (:func:`oracle_scores`,
    :func:`graded_oracle_scores`; the collective: the mean of all users'); ``"constant"``: no
    model scores, so sigma stays ``score.initial`` and fu alone selects. A model that does not
    exist yet (not in ``predictions``) scores nothing in every source.

    Args:
        config: the score's config.
        predictions: each existing model's prediction table ``Q`` over the population.
        behaviors: (N,) each controller's evaluation.
        criteria: each user's criterion.
    """
    return SOURCES[config.source](config, predictions, behaviors, criteria)


def _models(config: ScoreConfig, predictions: Mapping[str, np.ndarray], *_: object) -> dict:
    """What each model predicts."""
    return {name: q.mean(axis=1) for name, q in predictions.items()}


def _constant(*_: object) -> dict:
    """No model scores."""
    return {}


def _oracle(config: ScoreConfig, predictions: Mapping[str, np.ndarray],
            behaviors: Sequence[Behavior], criteria: Sequence[Criterion]) -> dict:
    """What a perfect model of each user would score: its hard share."""
    return _perfect(predictions, [oracle_scores(c.margins(behaviors)) for c in criteria])


def _graded_oracle(config: ScoreConfig, predictions: Mapping[str, np.ndarray],
                   behaviors: Sequence[Behavior], criteria: Sequence[Criterion]) -> dict:
    """What a graded perfect model of each user would score."""
    return _perfect(predictions, [graded_oracle_scores(c.margins(behaviors),
                                                       scale=config.oracle_scale_m)
                                  for c in criteria])


def _perfect(predictions: Mapping[str, np.ndarray], scores: list[np.ndarray]) -> dict:
    """Each user's perfect scores and the collective's (their mean), of the models there are."""
    perfect = {f"u{user}": value for user, value in enumerate(scores)}
    perfect["coll"] = np.mean(list(perfect.values()), axis=0)
    return {name: perfect[name] if name in predictions else None for name in perfect}


SOURCES = kinds.SCORE_SOURCES.registry({"models": _models, "oracle": _oracle,
                                        "graded_oracle": _graded_oracle, "constant": _constant})
"""Each ``score.source``'s scores: (config, predictions, behaviors, criteria) -> scores."""


def is_model(name: str) -> bool:
    """Whether ``name`` names a model: a user's, ``"u<k>"``, or the collective ``"coll"``."""
    return name == "coll" or (name[:1] == "u" and name[1:].isdigit()
                              and str(int(name[1:])) == name[1:])


def coordinate(*, scores: Mapping[str, np.ndarray | None], errors: Mapping[str, float | None],
               initial: float, size: int) -> tuple[np.ndarray, str]:
    """Combine the models' scores into sigma; return it and the rule used (module docstring).

    With n users: one user's model alone gives its score; two or more give the collective's
    if its error is below every one of theirs, else their elementwise maximum. For two users
    these are the paper's rules 1-3.

    Args:
        scores: model name (``"u0"``, ``"u1"``, ..., ``"coll"``) to its (size,) scores, or
            None (or absent) when the model does not exist yet.
        errors: model name to its error, given for every model that has scores.
        initial: sigma before any model exists (paper: 0.5).
        size: N, the population size.

    Returns:
        (sigma (size,), rule), rule one of ``"none"``, ``"u<k>"``, ``"coll"``, ``"indiv"``.

    Raises:
        ValueError: for an unknown model name, scores of the wrong shape or not finite, or a
            model with scores but no error.

    """
    for name in (*scores, *errors):
        if not is_model(name):
            raise ValueError(f"unknown model {name!r} (known: u0, u1, ..., coll)")
    have: dict[str, np.ndarray] = {}
    for name, value in scores.items():
        if value is None:
            continue
        value = np.asarray(value, dtype=np.float64)
        if value.shape != (size,) or not np.isfinite(value).all():
            raise ValueError(f"scores[{name!r}] must be {size} finite numbers, got {value.shape}")
        if errors.get(name) is None:
            raise ValueError(f"model {name!r} has scores but no error")
        have[name] = value
    users = sorted((n for n in have if n != "coll"), key=lambda n: int(n[1:]))
    if len(users) >= 2:
        if "coll" in have and all(float(errors["coll"]) < float(errors[n]) for n in users):
            return have["coll"].copy(), "coll"
        return np.maximum.reduce([have[n] for n in users]), "indiv"
    for name in (*users, "coll"):
        if name in have:
            return have[name].copy(), name
    return np.full(size, float(initial)), "none"
