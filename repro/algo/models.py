"""User models: a 12-12-1 sigmoid network trained by online backprop on preference tables (3.3.3).

The network maps a pair of controllers' features (F each, :mod:`repro.algo.features`; the
paper's are 5 light sensors and the compass at T/2, F = 6: the first controller's then the
second's) through 12 sigmoid hidden units to one sigmoid output, the predicted probability that
the first controller is preferred. It is trained toward
``target = (P[i, j] + 1) / 2`` for the pair (i, j).

Training (paper 3.3.3, details from the original code's ``USER_MODEL`` and its ``CBackProp``):
every weight and bias starts uniform in ``[-init_range, init_range]``; a sweep goes through
each table in turn, rows then columns, and makes one online update per entry used (the
diagonal is left out, or trained toward 0.5, per ``ModelConfig.diagonal``). An update is the
code's: all deltas from the current weights, then every weight gets ``momentum * (its previous
gradient step)`` and then its new gradient step ``learning_rate * delta * input``; the stored
"previous step" is the gradient step alone. After each sweep the sign of ``prediction - 0.5`` is
compared with every off-diagonal entry (a prediction of exactly 0.5 disagrees); training
succeeds when all agree and fails at the sweep cap (:func:`sweep_cap`). The model error is
``error_one_table`` or ``error_two_tables`` on success (by the number of tables used) and
``error_failed`` on failure. Tables of fewer than 2 controllers have no entries and are left out.

With ``ModelConfig.validation = "half"`` (the original's ``USER_MODEL::Evaluate``), after the
weights every cell of each table draws a uniform number: cells below 0.5 are trained on (and
checked) as above, the others are held out, and the model error is the held-out share wrong,
``errors / sum n_k^2``, whether or not training succeeded (a held-out entry is wrong when the
prediction is on the other side of 0.5 than its target; exactly 0.5 is not wrong, as in the
code). Rules 2-3 of the coordinated score then compare these shares.

Each arithmetic (``ModelConfig.arithmetic``) has one sequential loop, compiled with numba and
chosen once from :data:`LOOPS`: the first call in a fresh environment compiles it (about
2-3 s), later processes load the on-disk cache. ``"libm"`` (libm's exp, sums in input order)
is the one every run stored before the switch used; ``"portable"`` is :mod:`repro.algo.portable`,
the same on every machine and faster, equal to it only to rounding. The tests hold each loop
bit for bit to a plain per-sample numpy reference with the same arithmetic in the same order
(``benchmarks/reference_training.py``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numba
import numpy as np

from repro import kinds
from repro.algo import portable
from repro.algo.features import width as feature_width
from repro.config import ModelConfig


@dataclass(frozen=True, eq=False)
class ModelParams:
    """A user model's weights.

    Attributes:
        w1: (H, 2F + 1) hidden-layer weights; the last column is the bias.
        w2: (H + 1,) output weights; the last entry is the bias.
        arithmetic: ``"libm"`` or ``"portable"`` (:mod:`repro.algo.portable`), the arithmetic
            it was trained in and predicts in.

    """

    w1: np.ndarray
    w2: np.ndarray
    arithmetic: str = "libm"

    def __post_init__(self) -> None:
        w1 = np.array(self.w1, dtype=np.float64)
        w2 = np.array(self.w2, dtype=np.float64)
        if (w1.ndim != 2 or w1.shape[1] < 3 or w1.shape[1] % 2 == 0
                or w2.shape != (w1.shape[0] + 1,)):
            raise ValueError(f"ModelParams needs w1 (H, 2F + 1) and w2 (H + 1,), got "
                             f"{w1.shape} and {w2.shape}")
        if not (np.isfinite(w1).all() and np.isfinite(w2).all()):
            raise ValueError("ModelParams hold NaN or infinite values")
        PREDICTIONS[self.arithmetic]  # an unknown arithmetic is refused here
        for name, value in (("w1", w1), ("w2", w2)):
            value.setflags(write=False)
            object.__setattr__(self, name, value)

    @property
    def hidden(self) -> int:
        """H, the number of hidden units."""
        return int(self.w1.shape[0])

    @property
    def inputs(self) -> int:
        """2F, the inputs of a pair (the bias left out)."""
        return int(self.w1.shape[1]) - 1


@dataclass(frozen=True)
class TrainResult:
    """The outcome of one training.

    Attributes:
        params: the trained weights.
        success: whether every checked prediction's sign agreed with its entry.
        error: the model error (paper 3.3.3): failed, one table or two tables.
        sweeps: sweeps performed.
        updates: sample updates performed (``sweeps * n_entries``), charged as virtual time.
        checks: forward passes of the sign checks as described (every off-diagonal entry,
            every sweep; with held-out cells, one more pass over them); the implementation
            stops a check at its first disagreement, which changes nothing else.
        n_controllers: controllers in the tables used.
        n_entries: entries trained on per sweep.
        cap: the sweep cap.
        truncated: True if ``max_updates`` stopped the training before success or the cap.

    """

    params: ModelParams
    success: bool
    error: float
    sweeps: int
    updates: int
    checks: int
    n_controllers: int
    n_entries: int
    cap: int
    truncated: bool


def init_params(*, hidden: int, inputs: int, init_range: float,
                rng: np.random.Generator) -> ModelParams:
    """Fresh weights and biases for ``inputs`` (2F), uniform in ``[-init_range, init_range]``.

    w1 is drawn first, then w2.
    """
    split = hidden * (inputs + 1)
    flat = rng.uniform(-init_range, init_range, size=split + hidden + 1)
    return ModelParams(w1=flat[:split].reshape(hidden, inputs + 1), w2=flat[split:])


def predict(params: ModelParams, x: np.ndarray) -> np.ndarray:
    """Return the outputs for inputs ``x`` (..., 2F): P(the first of the pair is preferred)."""
    return PREDICTIONS[params.arithmetic](params.w1, params.w2, x)


def _forward(w1: np.ndarray, w2: np.ndarray, x: np.ndarray) -> np.ndarray:
    h = _sigmoid(x @ w1[:, :-1].T + w1[:, -1])
    return _sigmoid(h @ w2[:-1] + w2[-1])


def _sigmoid(a: np.ndarray) -> np.ndarray:
    with np.errstate(over="ignore"):
        return 1.0 / (1.0 + np.exp(-a))


PREDICTIONS = kinds.ARITHMETICS.registry({"libm": _forward, "portable": portable.predict})
"""Each arithmetic's prediction: (w1, w2, inputs) -> outputs."""


def sweep_cap(sizes: Sequence[int], config: ModelConfig) -> int:
    """Return the most sweeps a training may take, for tables of ``sizes`` controllers.

    ``"paper"``: ``sweep_factor * (m / 2 - n)``, m the entries (n_k^2 summed), n the controllers;
    ``"code"``: ``sweep_factor * sum n_k (n_k - 1) / 2`` (the code's factor was 1000). Rounded
    down, and never below ``min_sweeps``.
    """
    if config.sweep_rule == "paper":
        m = sum(k * k for k in sizes)
        raw = config.sweep_factor * (m / 2 - sum(sizes))
    else:
        raw = config.sweep_factor * sum(k * (k - 1) for k in sizes) / 2
    return max(config.min_sweeps, math.floor(raw))


def _check_table(k: int, features: np.ndarray, p: np.ndarray,
                 width: int) -> tuple[np.ndarray, np.ndarray]:
    features = np.asarray(features, dtype=np.float64)
    p = np.asarray(p)
    n = features.shape[0] if features.ndim == 2 else -1
    if features.shape != (n, width) or p.shape != (n, n):
        raise ValueError(f"table {k}: features must be n x {width} and P n x n, got "
                         f"{features.shape} and {p.shape}")
    if not np.isfinite(features).all():
        raise ValueError(f"table {k}: features hold NaN or infinite values")
    off = ~np.eye(n, dtype=bool)
    if (np.diag(p) != 0).any() or not np.isin(p[off], (-1, 1)).all():
        raise ValueError(f"table {k}: P must be 0 on the diagonal and +-1 elsewhere (complete)")
    if (p != -p.T).any():
        raise ValueError(f"table {k}: P must be antisymmetric")
    return features, p.astype(np.float64)


def _samples(tables: list[tuple[np.ndarray, np.ndarray]], diagonal: str,
             cells: Sequence[np.ndarray] | None = None) -> tuple:
    """Build the inputs (S, 2F + 1, bias last), the targets and the signs to check (0: none).

    ``cells``: per table an (n, n) bool mask of the cells to use (by default all).
    """
    xs, targets, signs = [], [], []
    for k, (features, p) in enumerate(tables):
        n = features.shape[0]
        i, j = np.divmod(np.arange(n * n), n)  # row-major, the code's order
        keep = (i != j) | (diagonal == "half")
        if cells is not None:
            keep = keep & cells[k].ravel()
        i, j = i[keep], j[keep]
        xs.append(np.hstack([features[i], features[j], np.ones((i.size, 1))]))
        targets.append((p[i, j] + 1.0) / 2.0)
        signs.append(p[i, j])
    return np.vstack(xs), np.concatenate(targets), np.concatenate(signs)


def train_model(*, tables: Sequence[tuple[np.ndarray, np.ndarray]], config: ModelConfig,
                rng: np.random.Generator, max_updates: int | None = None) -> TrainResult:
    """Train a fresh user model on one table (individual) or two (collective), paper 3.3.3.

    Args:
        tables: (features (n, F), P (n, n)) pairs, each complete (off-diagonal +-1,
            antisymmetric), F the width of ``config.features``; tables of fewer than 2
            controllers are left out.
        config: network size, learning rule, sweep cap and model errors.
        rng: the models stream (initial weights only).
        max_updates: optional budget of sample updates; training stops before a sweep that
            would exceed it (``truncated``), e.g. when the run would end first.

    Returns:
        The trained model and how training went.

    Raises:
        ValueError: for malformed tables, or no table of 2 or more controllers.

    """
    width = feature_width(config)
    checked = [_check_table(k, f, p, width) for k, (f, p) in enumerate(tables)]
    used = [t for t in checked if t[0].shape[0] >= 2]
    if not used:
        raise ValueError("no table has 2 or more controllers: nothing to train on")
    sizes = [t[0].shape[0] for t in used]
    cap = sweep_cap(sizes, config)
    budget = np.iinfo(np.int64).max if max_updates is None else int(max_updates)
    params = init_params(hidden=config.hidden, inputs=2 * width, init_range=config.init_range,
                         rng=rng)
    train_cells = None
    if config.validation == "half":
        train_cells = [rng.uniform(0.0, 1.0, size=(n, n)) < 0.5 for n in sizes]
    x, target, sign = _samples(used, config.diagonal, train_cells)
    w1, w2 = params.w1.copy(), params.w2.copy()
    if target.size == 0:  # every cell held out: nothing to learn, no error (the code's iter 0)
        sweeps, success = 1, True
    else:
        loop = LOOPS[config.arithmetic]
        sweeps, success = loop(x, target, sign, w1, w2, config.learning_rate, config.momentum,
                               cap, budget)
    n_entries = int(target.size)
    n_checked = int(np.count_nonzero(sign))
    trained = ModelParams(w1=w1, w2=w2, arithmetic=config.arithmetic)
    held_out_checks = 0
    if train_cells is not None:
        held_x, _, held_sign = _samples(used, "skip", [~c for c in train_cells])
        held_out_checks = int(held_sign.size)
        error = _held_out_errors(trained, held_x, held_sign) / sum(n * n for n in sizes)
    elif success:
        error = config.error_one_table if len(used) == 1 else config.error_two_tables
    else:
        error = config.error_failed
    return TrainResult(
        params=trained, success=bool(success), error=float(error), sweeps=int(sweeps),
        updates=int(sweeps) * n_entries, checks=int(sweeps) * n_checked + held_out_checks,
        n_controllers=sum(sizes), n_entries=n_entries, cap=cap,
        truncated=not success and sweeps < cap)


def _held_out_errors(params: ModelParams, x: np.ndarray, sign: np.ndarray) -> int:
    """How many held-out entries the model puts on the wrong side of 0.5 (0.5 itself: not)."""
    if sign.size == 0:
        return 0
    out = predict(params, x[:, :-1])
    return int(np.count_nonzero(((out < 0.5) & (sign > 0)) | ((out > 0.5) & (sign < 0))))


@numba.njit(cache=True)
def _hidden_sums(x, s, wt, a):  # pragma: no cover
    """Set ``a[k]`` to sample s's hidden-unit input, summed over the inputs in order from 0.0."""
    n_in, hidden = wt.shape
    x0 = x[s, 0]
    for k in range(hidden):
        a[k] = 0.0 + wt[0, k] * x0
    for d in range(1, n_in):
        xd = x[s, d]
        for k in range(hidden):
            a[k] += wt[d, k] * xd


@numba.njit(cache=True)
def _output(a, w2, h):  # pragma: no cover
    """Return the output for hidden inputs ``a``, leaving the hidden outputs in ``h``."""
    hidden = a.size
    o = w2[hidden]
    for k in range(hidden):
        hk = 1.0 / (1.0 + math.exp(-a[k]))
        h[k] = hk
        o += w2[k] * hk
    return 1.0 / (1.0 + math.exp(-o))


@numba.njit(cache=True, nogil=True)  # the live pages answer while it trains
def _train_libm(x, target, sign, w1, w2, lr, momentum, cap, budget):  # pragma: no cover
    """Run the compiled loop, updating w1, w2 in place; return (sweeps, success).

    Every floating-point operation is the one-sample-at-a-time update's, in its order, so the
    weights are bitwise those of the plain per-sample reference; only the work around them is
    arranged for speed. The hidden weights are held transposed (inputs x hidden) so the loops
    over the hidden units vectorise without reordering any sum. A sample's weight update also
    computes the next sample's hidden inputs (it needs the updated weights anyway), and the last
    sample's update those of sample 0, which the sign check and the next sweep reuse. The sign
    check starts at the entry that disagreed last time: it stops at a disagreement in any
    order, so whether all agree (the only thing it returns) does not change.
    """
    n_samples, n_in = x.shape  # n_in includes the bias column
    hidden = w1.shape[0]
    wt = np.empty((n_in, hidden))
    for k in range(hidden):
        for d in range(n_in):
            wt[d, k] = w1[k, d]
    pwt = np.zeros((n_in, hidden))
    pw2 = np.zeros(hidden + 1)
    a = np.empty(hidden)  # hidden inputs of the next sample to train on
    h = np.empty(hidden)
    g = np.empty(hidden)  # learning rate x hidden deltas
    checked = np.empty(n_samples, dtype=np.int64)  # the entries the sign check looks at
    n_checked = 0
    for s in range(n_samples):
        if sign[s] != 0.0:
            checked[n_checked] = s
            n_checked += 1
    first = 0  # where the sign check starts
    sweeps = 0
    success = False
    if n_samples > 0:
        _hidden_sums(x, 0, wt, a)
    while sweeps < cap and (sweeps + 1) * n_samples <= budget:
        for s in range(n_samples):
            o = _output(a, w2, h)
            do = o * (1.0 - o) * (target[s] - o)
            lr_do = lr * do
            for k in range(hidden):
                g[k] = lr * (h[k] * (1.0 - h[k]) * do * w2[k])
            for k in range(hidden):
                step = lr_do * h[k]
                w2[k] = (w2[k] + momentum * pw2[k]) + step
                pw2[k] = step
            w2[hidden] = (w2[hidden] + momentum * pw2[hidden]) + lr_do
            pw2[hidden] = lr_do
            nxt = s + 1 if s + 1 < n_samples else 0
            xd = x[s, 0]
            xn = x[nxt, 0]
            for k in range(hidden):
                step = g[k] * xd
                v = (wt[0, k] + momentum * pwt[0, k]) + step
                wt[0, k] = v
                pwt[0, k] = step
                a[k] = 0.0 + v * xn
            for d in range(1, n_in):
                xd = x[s, d]
                xn = x[nxt, d]
                for k in range(hidden):
                    step = g[k] * xd
                    v = (wt[d, k] + momentum * pwt[d, k]) + step
                    wt[d, k] = v
                    pwt[d, k] = step
                    a[k] += v * xn
        sweeps += 1
        success = True
        for c in range(n_checked):
            i = first + c
            if i >= n_checked:
                i -= n_checked
            si = checked[i]
            if si == 0:
                o = _output(a, w2, h)
            else:
                _hidden_sums(x, si, wt, h)
                o = _output(h, w2, h)
            if not (o - 0.5) * sign[si] > 0.0:
                success = False
                first = i
                break
        if success:
            break
    for k in range(hidden):
        for d in range(n_in):
            w1[k, d] = wt[d, k]
    return sweeps, success


LOOPS = kinds.ARITHMETICS.registry({"libm": _train_libm, "portable": portable.train})
"""Each arithmetic's one training loop, compiled (its plain reference is in the tests)."""
