"""User-model training and prediction in portable arithmetic (``models.arithmetic = "portable"``).

The same network, learning rule and sign checks as :mod:`repro.algo.models`, with three changes
to the arithmetic, each exact in its own terms and the same on every machine:

- the exponential is :mod:`repro.algo.arith`'s, not libm's or numpy's;
- the output unit sums its hidden terms in 8 lanes (unit k into lane k mod 8, each lane in
  order from 0.0), then ``((l0 + l1) + (l2 + l3)) + ((l4 + l5) + (l6 + l7))``, then the bias;
- the next sample's hidden inputs come from the update's two halves: before this sample's step
  is known, ``b = V . x_next`` with ``V = W + momentum * (previous step)``; after it,
  ``a_next = b + g * (x . x_next)``, since this step is ``g`` times ``x`` (``g`` the learning
  rate times the hidden deltas). So the next forward pass need not wait for the whole weight
  update, which is what makes the loop faster. The weights themselves follow the code's rule
  ``W <- (W + momentum * previous step) + step`` exactly as before.

Everything else (initial weights, sample order, the sweep cap and budget, sign checks on the
weights after each sweep) is :func:`repro.algo.models.train_model`'s. Results agree with the
``"libm"`` arithmetic to rounding, not bitwise, so runs made with one do not replay with the
other; the config switch keeps them apart. :func:`train` is the compiled loop (the tests hold
it bit for bit to a plain per-sample reference), :func:`predict` the vectorised forward pass
its sign check sees. The hidden layer is padded to a
multiple of 8 units whose outputs are held at exactly 0, so they change nothing.
"""

from __future__ import annotations

import numba
import numpy as np

from repro.algo.arith import exp, exp_array

LANES = 8


@numba.njit(cache=True)
def padded(hidden):
    """The hidden layer's padded size, a multiple of :data:`LANES`."""
    return (hidden + LANES - 1) // LANES * LANES


@numba.njit(inline="always", error_model="numpy")
def _hidden_outputs(a, mask, h):  # pragma: no cover
    for k in range(a.size):
        h[k] = mask[k] / (1.0 + exp(-a[k]))


@numba.njit(inline="always", error_model="numpy")
def _output(w2, bias, h, lanes):  # pragma: no cover
    for j in range(LANES):
        lanes[j] = 0.0
    for start in range(0, h.size, LANES):
        for j in range(LANES):
            lanes[j] += w2[start + j] * h[start + j]
    z = (((lanes[0] + lanes[1]) + (lanes[2] + lanes[3]))
         + ((lanes[4] + lanes[5]) + (lanes[6] + lanes[7]))) + bias
    return 1.0 / (1.0 + exp(-z))


@numba.njit(inline="always", error_model="numpy")
def _hidden_inputs(x, s, wt, a):  # pragma: no cover
    """``a[k]`` = sum over the inputs d, in order from 0.0, of ``wt[d, k] * x[s, d]``."""
    x0 = x[s, 0]
    for k in range(a.size):
        a[k] = 0.0 + wt[0, k] * x0
    for d in range(1, wt.shape[0]):
        xd = x[s, d]
        for k in range(a.size):
            a[k] += wt[d, k] * xd


@numba.njit(cache=True, nogil=True, error_model="numpy")  # see models._train_libm
def train(x, target, sign, w1, w2, lr, momentum, cap, budget):  # pragma: no cover
    """Run the compiled loop, updating w1, w2 in place; return (sweeps, success)."""
    n_samples, n_in = x.shape
    hidden = w1.shape[0]
    size = padded(hidden)
    v = np.zeros((n_in, size))  # W + momentum * the previous step (inputs x hidden)
    wt = np.zeros((n_in, size))  # W, after each sweep
    w2p = np.zeros(size)
    mask = np.zeros(size)
    for k in range(hidden):
        mask[k] = 1.0
        w2p[k] = w2[k]
        for d in range(n_in):
            v[d, k] = w1[k, d]
            wt[d, k] = w1[k, d]
    bias = w2[hidden]
    bias_step = 0.0
    g = np.zeros(size)  # the previous update's learning rate x hidden deltas
    w2_step = np.zeros(size)
    a = np.empty(size)
    b = np.empty(size)
    h = np.empty(size)
    lanes = np.empty(LANES)
    dots = np.empty(n_samples)  # x[s] . x[s + 1], cyclic
    for s in range(n_samples):
        nxt = s + 1 if s + 1 < n_samples else 0
        total = 0.0
        for d in range(n_in):
            total += x[s, d] * x[nxt, d]
        dots[s] = total
    checked = np.empty(n_samples, dtype=np.int64)
    n_checked = 0
    for s in range(n_samples):
        if sign[s] != 0.0:
            checked[n_checked] = s
            n_checked += 1
    first = 0  # where the sign check starts: the entry that disagreed last
    sweeps = 0
    success = False
    prev = 0
    _hidden_inputs(x, 0, wt, a)
    while sweeps < cap and (sweeps + 1) * n_samples <= budget:
        for s in range(n_samples):
            nxt = s + 1 if s + 1 < n_samples else 0
            _hidden_outputs(a, mask, h)
            o = _output(w2p, bias, h, lanes)
            # row 0 starts b, rather than zeroing it first: the same bits, and 8% faster per
            # update (measured side by side)
            xp = x[prev, 0]
            xn = x[nxt, 0]
            for k in range(size):
                step = g[k] * xp
                vk = (v[0, k] + step) + momentum * step
                v[0, k] = vk
                b[k] = 0.0 + vk * xn
            for d in range(1, n_in):
                xp = x[prev, d]
                xn = x[nxt, d]
                for k in range(size):
                    step = g[k] * xp
                    vk = (v[d, k] + step) + momentum * step
                    v[d, k] = vk
                    b[k] += vk * xn
            do = (o * (1.0 - o)) * (target[s] - o)
            lr_do = lr * do
            dot = dots[s]
            for k in range(size):
                gk = ((lr * w2p[k]) * (h[k] * (1.0 - h[k]))) * do
                g[k] = gk
                a[k] = b[k] + gk * dot
            for k in range(size):
                step = lr_do * h[k]
                w2p[k] = (w2p[k] + momentum * w2_step[k]) + step
                w2_step[k] = step
            bias = (bias + momentum * bias_step) + lr_do
            bias_step = lr_do
            prev = s
        sweeps += 1
        for d in range(n_in):
            xp = x[prev, d]
            for k in range(size):
                wt[d, k] = v[d, k] + g[k] * xp
        success = True
        for c in range(n_checked):
            i = first + c
            if i >= n_checked:
                i -= n_checked
            si = checked[i]
            _hidden_inputs(x, si, wt, h)
            _hidden_outputs(h, mask, h)
            if not (_output(w2p, bias, h, lanes) - 0.5) * sign[si] > 0.0:
                success = False
                first = i
                break
        if success:
            break
    for k in range(hidden):
        w2[k] = w2p[k]
        for d in range(n_in):
            w1[k, d] = wt[d, k]
    w2[hidden] = bias
    return sweeps, success


def forward(wt, w2p, bias, mask, x):
    """Outputs and hidden outputs for inputs ``x`` (..., n_in), as the compiled loop's."""
    a = 0.0 + x[..., :1] * wt[0]
    for d in range(1, wt.shape[0]):
        a = a + x[..., d:d + 1] * wt[d]
    h = mask / (1.0 + exp_array(-a))
    return output_of(w2p, bias, h), h


def output_of(w2p, bias, h):
    """The output for hidden outputs ``h`` (..., padded size), as the compiled loop's."""
    terms = (w2p * h).reshape(*h.shape[:-1], -1, LANES)
    lanes = np.zeros(terms.shape[:-2] + (LANES,))
    for start in range(terms.shape[-2]):
        lanes = lanes + terms[..., start, :]
    z = (((lanes[..., 0] + lanes[..., 1]) + (lanes[..., 2] + lanes[..., 3]))
         + ((lanes[..., 4] + lanes[..., 5]) + (lanes[..., 6] + lanes[..., 7]))) + bias
    return 1.0 / (1.0 + exp_array(-z))


def pad_weights(w1, w2):
    """The compiled loop's layout of (w1, w2): transposed and padded, with the padding's mask."""
    hidden, n_in = w1.shape
    size = padded(hidden)
    wt = np.zeros((n_in, size))
    wt[:, :hidden] = w1.T
    w2p = np.zeros(size)
    w2p[:hidden] = w2[:hidden]
    mask = np.zeros(size)
    mask[:hidden] = 1.0
    return wt, w2p, mask


def predict(w1: np.ndarray, w2: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Outputs for inputs ``x`` (..., 12): bitwise those the compiled loop's sign check sees."""
    wt, w2p, mask = pad_weights(w1, w2)
    x = np.asarray(x, dtype=np.float64)
    with_bias = np.concatenate([x, np.ones(x.shape[:-1] + (1,))], axis=-1)
    return forward(wt, w2p, w2[-1], mask, with_bias)[0]
