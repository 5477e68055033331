"""Behaviour statistics of a set of controllers under a physics config: what can a model learn?

The user models see 6 features per controller at the middle step (the 5 light sensors and the
compass); the surrogate "rightmost" orders a pair by the body's x at that step. This module
measures, for random controllers (weights uniform in [-1, 1]) and optionally evolved ones (the
best of each generation of stored runs, plus small mutants of them), how the robot behaves
and how well the features predict x at T/2, one column each (:data:`COLUMNS_HELP`, also the
epilog of ``repro probe --help``). Everything is seeded: the same arguments give the same table.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from repro.behavior import N_WEIGHTS
from repro.config import PhysicsConfig

if TYPE_CHECKING:  # the physics is imported where it runs: `repro --help` reads COLUMNS_HELP
    from repro.evaluations import Evaluations

_TIP_COS = 0.5  # cos 60 degrees: the body's up axis is tipped beyond this
_RIDGE = 1e-3  # ridge penalty of the quadratic fits (standardised features)
_MAX_TRAIN_PAIRS = 20000

COLUMNS = ("variant", "controllers", "n", "tipped", "upside down",
           "median abs heading change (deg)", "median net distance", "median path length",
           "median final y", "reached y>=Yb",
           "R2 lin", "R2 quad", "pairwise lin", "pairwise quad", "median 1e-6 shift")
COLUMNS_HELP = """\
- tipped: the body's up axis tilted more than 60 degrees at some step; upside down: the up
  axis points below the horizon at the last step;
- heading change: the absolute change of the body's heading (``kinematics.heading``) from the
  start to the last step, in degrees; net distance and path length of the body on the ground;
  final y; the share that reached y >= barrier_y at some step;
- R^2 lin / quad: the held-out R^2 (k-fold, out-of-fold predictions pooled) of a least-squares
  fit of x at T/2 on the 6 features (with an intercept), and on all their monomials of degree
  <= 2 (a small ridge, features standardised on the training fold);
- pairwise lin / quad: how often a logistic model on the DIFFERENCE of two controllers'
  (linear or quadratic) features orders a held-out pair by x at T/2 (the task of a user model:
  pairs are drawn within each fold's held-out controllers; 0.5 is chance);
- 1e-6 shift: the median distance between the final positions of a controller and of the same
  controller with one random weight moved by 1e-6 (chaos: how repeatable a behaviour is).
"""


def measure(weights: np.ndarray, physics: PhysicsConfig, *, seed: int = 0,
            folds: int = 5, shift: float = 1e-6,
            evaluations: Evaluations | None = None) -> dict[str, float]:
    """The statistics of :data:`COLUMNS_HELP` for one set of controllers under ``physics``.

    Args:
        weights: (n, 44) one controller per row, n >= 2 * folds.
        physics: the world's parameters.
        seed: seeds the folds, the pairs and the perturbed weights.
        folds: k of the k-fold cross-validation.
        shift: the size of the weight change of the sensitivity column.
        evaluations: where the physics runs (in this process by default): the same values.

    Returns:
        One value per column of :data:`COLUMNS` after the first two (``n`` included).

    Raises:
        ValueError: if there are fewer than 2 * folds controllers.
    """
    weights = np.asarray(weights, dtype=np.float64)
    n = weights.shape[0]
    if weights.ndim != 2 or n < 2 * folds:
        raise ValueError(f"the probe needs at least {2 * folds} controllers, got {n}")
    rng = np.random.default_rng(seed)
    features, x_mid = np.empty((n, 6)), np.empty(n)
    tipped, upside, turn = np.empty(n, bool), np.empty(n, bool), np.empty(n)
    net, path, final_y, reached = np.empty(n), np.empty(n), np.empty(n), np.empty(n, bool)
    finals = np.empty((n, 2))
    from repro.evaluations import Evaluations
    from repro.physics import kinematics

    evaluations = Evaluations() if evaluations is None else evaluations
    for i, (behavior, poses) in enumerate(evaluations.with_poses(weights, physics)):
        features[i], x_mid[i] = behavior.features, behavior.x_middle
        up_z = 1.0 - 2.0 * (poses[:, 3] ** 2 + poses[:, 4] ** 2)  # R[2, 2] of the body
        tipped[i], upside[i] = up_z.min() < _TIP_COS, up_z[-1] < 0.0
        turn[i] = abs(math.degrees(kinematics.heading(poses[-1])))  # the start faces +y: 0
        xy = behavior.xy
        finals[i] = xy[-1]
        net[i] = math.hypot(*(xy[-1] - physics.start_xy))
        path[i] = np.hypot(*np.diff(np.vstack([physics.start_xy, xy]), axis=0).T).sum()
        final_y[i], reached[i] = xy[-1, 1], behavior.reached(physics.barrier_y)
    moved = weights.copy()
    index = rng.integers(0, N_WEIGHTS, n)
    moved[np.arange(n), index] += shift * rng.choice([-1.0, 1.0], n)
    shifted = evaluations(moved, physics)
    displacement = np.array([math.hypot(*(b.xy[-1] - f)) for b, f in zip(shifted, finals,
                                                                           strict=True)])
    fold_of = rng.permutation(n) % folds
    return {
        "n": n, "tipped": tipped.mean(), "upside down": upside.mean(),
        "median abs heading change (deg)": float(np.median(turn)),
        "median net distance": float(np.median(net)),
        "median path length": float(np.median(path)),
        "median final y": float(np.median(final_y)), "reached y>=Yb": reached.mean(),
        "R2 lin": heldout_r2(features, x_mid, fold_of, quadratic=False),
        "R2 quad": heldout_r2(features, x_mid, fold_of, quadratic=True),
        "pairwise lin": pairwise_accuracy(features, x_mid, fold_of, rng, quadratic=False),
        "pairwise quad": pairwise_accuracy(features, x_mid, fold_of, rng, quadratic=True),
        "median 1e-6 shift": float(np.median(displacement)),
    }


def _design(train: np.ndarray, data: np.ndarray, quadratic: bool) -> np.ndarray:
    """Features standardised by the training rows, with their products when ``quadratic``."""
    mean, std = train.mean(axis=0), train.std(axis=0)
    z = (data - mean) / np.where(std > 0, std, 1.0)
    if not quadratic:
        return z
    i, j = np.triu_indices(z.shape[1])
    return np.hstack([z, z[:, i] * z[:, j]])


def heldout_r2(features: np.ndarray, target: np.ndarray, fold_of: np.ndarray, *,
               quadratic: bool) -> float:
    """The k-fold held-out R^2 of a least-squares fit of ``target`` on the features.

    Args:
        features: (n, d) one row per controller.
        target: (n,) what to predict.
        fold_of: (n,) each row's fold.
        quadratic: fit on the monomials of degree <= 2 (ridge ``_RIDGE``) instead of linearly.

    Returns:
        1 - (sum of squared out-of-fold errors) / (sum of squares around the mean).
    """
    predicted = np.empty_like(target)
    for fold in np.unique(fold_of):
        test, train = fold_of == fold, fold_of != fold
        a = _design(features[train], features[train], quadratic)
        a = np.hstack([np.ones((a.shape[0], 1)), a])
        penalty = np.diag([0.0] + [_RIDGE * a.shape[0] if quadratic else 0.0] * (a.shape[1] - 1))
        coef = np.linalg.lstsq(a.T @ a + penalty, a.T @ target[train], rcond=None)[0]
        b = _design(features[train], features[test], quadratic)
        predicted[test] = coef[0] + b @ coef[1:]
    total = ((target - target.mean()) ** 2).sum()
    return float(1.0 - ((target - predicted) ** 2).sum() / total) if total > 0 else math.nan


def _pairs(rows: np.ndarray, target: np.ndarray, rng: np.random.Generator,
           limit: int) -> tuple[np.ndarray, np.ndarray]:
    """Pairs (i, j) of ``rows`` with different targets: all of them, or ``limit`` at random."""
    i, j = np.triu_indices(rows.size, k=1)
    i, j = rows[i], rows[j]
    keep = target[i] != target[j]
    i, j = i[keep], j[keep]
    if i.size > limit:
        pick = np.sort(rng.choice(i.size, limit, replace=False))
        i, j = i[pick], j[pick]
    return i, j


def pairwise_accuracy(features: np.ndarray, target: np.ndarray, fold_of: np.ndarray,
                      rng: np.random.Generator, *, quadratic: bool) -> float:
    """How often a logistic model on feature differences orders a held-out pair by ``target``.

    The model is a score ``s(f) = w . phi(f)`` (phi: standardised features, with their products
    when ``quadratic``) and P(i above j) = sigmoid(s(f_i) - s(f_j)), fitted by L-BFGS with a
    small L2 penalty on the pairs of the training rows; it is tested on the pairs of each fold's
    held-out rows.

    Args:
        features: (n, d) one row per controller.
        target: (n,) the order to learn (x at T/2).
        fold_of: (n,) each row's fold.
        rng: draws the training pairs when there are more than ``_MAX_TRAIN_PAIRS``.
        quadratic: use the monomials of degree <= 2.

    Returns:
        The share of held-out pairs ordered right (ties in the score count half); NaN if no
        fold has a pair to learn from and one to test.
    """
    right, total = 0.0, 0
    for fold in np.unique(fold_of):
        test, train = np.flatnonzero(fold_of == fold), np.flatnonzero(fold_of != fold)
        phi_train = _design(features[train], features, quadratic)
        i, j = _pairs(train, target, rng, _MAX_TRAIN_PAIRS)
        if i.size == 0:  # every training row has the same target: nothing to learn here
            continue
        d = phi_train[i] - phi_train[j]
        y = np.where(target[i] > target[j], 1.0, -1.0)
        w = _fit_logistic(d, y)
        i, j = _pairs(test, target, rng, np.iinfo(np.int64).max)
        margin = (phi_train[i] - phi_train[j]) @ w * np.sign(target[i] - target[j])
        right += (margin > 0).sum() + 0.5 * (margin == 0).sum()
        total += i.size
    return float(right / total) if total else math.nan


def _fit_logistic(d: np.ndarray, y: np.ndarray, l2: float = 1e-3) -> np.ndarray:
    """Weights minimising mean log(1 + exp(-y w.d)) + l2 |w|^2 (no intercept: antisymmetric)."""

    def loss(w: np.ndarray) -> tuple[float, np.ndarray]:
        m = y * (d @ w)
        value = np.logaddexp(0.0, -m).mean() + l2 * w @ w
        grad = -(d.T @ (y * _sigmoid(-m))) / y.size + 2.0 * l2 * w
        return float(value), grad

    from scipy import optimize

    result = optimize.minimize(loss, np.zeros(d.shape[1]), jac=True, method="L-BFGS-B",
                               options={"maxiter": 500})
    return result.x


def _sigmoid(z: np.ndarray) -> np.ndarray:
    return np.exp(-np.logaddexp(0.0, -z))


def random_weights(n: int, *, seed: int, init_range: float = 1.0) -> np.ndarray:
    """``n`` controllers with weights uniform in [-init_range, init_range] (paper 3.3.1)."""
    rng = np.random.default_rng(seed)
    return rng.uniform(-init_range, init_range, (n, N_WEIGHTS))


def evolved_weights(run_dirs: Sequence[str | Path], *, mutants: int, scale: float,
                    seed: int) -> np.ndarray:
    """The distinct best controllers of the generations of stored runs, and mutants of them.

    Args:
        run_dirs: run directories (their ``generations.parquet`` column ``best_weights``).
        mutants: how many mutants of each distinct best (each weight + N(0, scale)).
        scale: the mutants' standard deviation.
        seed: seeds the mutations.

    Returns:
        (k (1 + mutants), 44): the bests in order of first appearance, then the mutants.

    Raises:
        repro.store.StoreError: if a directory is not a complete run.
    """
    from repro import store

    bests: list[np.ndarray] = []
    for run_dir in run_dirs:
        column = store.read_run(run_dir)["generations"].column("best_weights").to_pylist()
        bests += [np.asarray(w, dtype=np.float64) for w in column if w is not None]
    matrix = np.array(bests).reshape(-1, N_WEIGHTS)
    _, first = np.unique(matrix, axis=0, return_index=True)
    distinct = matrix[np.sort(first)]
    rng = np.random.default_rng(seed)
    children = np.repeat(distinct, mutants, axis=0)
    children = children + rng.normal(0.0, scale, children.shape)
    return np.vstack([distinct, children])


def table(rows: Sequence[tuple[str, str, np.ndarray, PhysicsConfig]], *, seed: int = 0,
          folds: int = 5, evaluations: Evaluations | None = None) -> str:
    """The Markdown table of :func:`measure`, one row per (variant, controllers) pair.

    Args:
        rows: (variant label, controller-set label, weights (n, 44), physics) per row.
        seed: passed to :func:`measure` (the same for every row, so rows of the same
            controllers perturb the same weights).
        folds: k of the cross-validation.
        evaluations: passed to :func:`measure`.

    Returns:
        The table, header included, one line per row.
    """
    lines = ["| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    for variant, label, weights, physics in rows:
        stats = measure(weights, physics, seed=seed, folds=folds, evaluations=evaluations)
        cells = [variant, label] + [_cell(stats[c]) for c in COLUMNS[2:]]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _cell(value: float) -> str:
    if isinstance(value, int | np.integer):
        return str(value)
    if math.isnan(value):  # e.g. no two controllers with different x at T/2
        return "-"
    return f"{value:.3g}" if abs(value) >= 1 else f"{value:.3f}"
