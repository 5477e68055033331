"""The plain per-sample numpy references the compiled training loops are held to, bit for bit.

One per arithmetic of :data:`repro.algo.models.LOOPS`, each with the same floating-point
operations in the same order as its compiled loop, one sample at a time (vectorised over the
hidden units only). :func:`trained_plainly` runs ``train_model`` with them in place of the
compiled loops, so everything around the loop (samples, initial weights, held-out cells, the
model error) is the product's own.
"""

from __future__ import annotations

import math
from unittest import mock

import numpy as np

from repro.algo import models
from repro.algo.arith import exp_array
from repro.algo.portable import forward, output_of, pad_weights


def libm(x, target, sign, w1, w2, lr, momentum, cap, budget):
    """Run the plain per-sample reference: one sample at a time, vectorised over hidden units.

    Sums run over the inputs in order from 0.0 and over the hidden units in order from the
    output bias, and ``math.exp`` is the exponential (numpy's own differs in the last bit),
    so the result is bitwise that of ``repro.algo.models._train_libm``.
    """
    n_samples = x.shape[0]
    hidden = w1.shape[0]
    pw1 = np.zeros_like(w1)
    pw2 = np.zeros_like(w2)

    def output(s):
        a = np.zeros(hidden)
        for d in range(x.shape[1]):
            a += w1[:, d] * x[s, d]
        h = 1.0 / (1.0 + np.array([math.exp(-v) for v in a]))
        o = w2[hidden]
        for k in range(hidden):
            o += w2[k] * h[k]
        return 1.0 / (1.0 + math.exp(-o)), h

    sweeps = 0
    while sweeps < cap and (sweeps + 1) * n_samples <= budget:
        for s in range(n_samples):
            o, h = output(s)
            do = o * (1.0 - o) * (target[s] - o)
            dh = h * (1.0 - h) * do * w2[:hidden]
            g1 = (lr * dh)[:, None] * x[s][None, :]
            g2 = (lr * do) * np.append(h, 1.0)
            w1 += momentum * pw1
            w1 += g1
            w2 += momentum * pw2
            w2 += g2
            pw1, pw2 = g1, g2
        sweeps += 1
        if all((output(s)[0] - 0.5) * sign[s] > 0.0 for s in np.flatnonzero(sign)):
            return sweeps, True
    return sweeps, False


def portable(x, target, sign, w1, w2, lr, momentum, cap, budget):
    """Run the portable loop's plain per-sample reference, updating w1, w2 in place.

    Returns (sweeps, success), bitwise those of ``repro.algo.portable.train``.
    """
    n_samples = x.shape[0]
    hidden = w1.shape[0]
    wt, w2p, mask = pad_weights(w1, w2)
    v = wt.copy()
    bias, bias_step = w2[hidden], 0.0
    g = np.zeros_like(w2p)
    w2_step = np.zeros_like(w2p)
    following = np.roll(np.arange(n_samples), -1)
    dots = np.array([_ordered_sum(x[s] * x[following[s]]) for s in range(n_samples)])
    a = 0.0 + x[0, 0] * wt[0]
    for d in range(1, wt.shape[0]):
        a = a + x[0, d] * wt[d]
    sweeps, prev = 0, 0
    while sweeps < cap and (sweeps + 1) * n_samples <= budget:
        for s in range(n_samples):
            nxt = following[s]
            h = mask / (1.0 + exp_array(-a))
            o = output_of(w2p, bias, h)
            step = x[prev][:, None] * g[None, :]
            v = (v + step) + momentum * step
            b = 0.0 + v[0] * x[nxt, 0]
            for d in range(1, v.shape[0]):
                b = b + v[d] * x[nxt, d]
            do = (o * (1.0 - o)) * (target[s] - o)
            lr_do = lr * do
            g = ((lr * w2p) * (h * (1.0 - h))) * do
            a = b + g * dots[s]
            w2_new_step = lr_do * h
            w2p = (w2p + momentum * w2_step) + w2_new_step
            w2_step = w2_new_step
            bias, bias_step = (bias + momentum * bias_step) + lr_do, lr_do
            prev = s
        sweeps += 1
        wt = v + x[prev][:, None] * g[None, :]
        outputs = forward(wt, w2p, bias, mask, x[sign != 0])[0]
        if np.all((outputs - 0.5) * sign[sign != 0] > 0.0):
            w1[:], w2[:hidden], w2[hidden] = wt[:, :hidden].T, w2p[:hidden], bias
            return sweeps, True
    w1[:], w2[:hidden], w2[hidden] = wt[:, :hidden].T, w2p[:hidden], bias
    return sweeps, False


def _ordered_sum(values: np.ndarray) -> float:
    total = 0.0
    for value in values:
        total += value
    return total


PLAIN = {"libm": libm, "portable": portable}


def trained_plainly():
    """Within it, ``train_model`` runs the plain references instead of the compiled loops."""
    return mock.patch.dict(models.LOOPS, PLAIN)
