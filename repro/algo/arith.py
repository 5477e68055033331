"""An exponential made of IEEE-754 double operations only: the same bits on every machine.

libm's ``exp`` (what numba's ``math.exp`` calls) and numpy's ``np.exp`` (SIMD code chosen by
the CPU) are each within an ulp of the truth, but not the same function everywhere: a glibc
release or a CPU without AVX-512 may round a few inputs the other way. This one uses only
additions, multiplications, a table and bit operations, each exactly specified by IEEE 754, so a
given input gives the same bits on any machine, in numba (:func:`exp`) and numpy
(:func:`exp_array`) alike.

Method: ``m = round(x * 64 / ln 2)``, ``r = x - m ln 2 / 64`` (two-part constant, so the
product is exact), ``|r| <= ln 2 / 128``; then ``exp(x) = 2^(m // 64) T[m % 64] (1 + p(r))``
with ``T[j] = 2^(j / 64)`` correctly rounded (computed with :mod:`decimal` at import) and ``p``
the Taylor polynomial of ``e^r - 1`` to degree 5 (truncation below 4e-17). The result is within
1 ulp of the true value (tested). At or below -708 it is 0 and at or above 709 infinite, where
a sigmoid has saturated either way; NaN stays NaN.
"""

from __future__ import annotations

import decimal
import math

import numba
import numpy as np
from numba import types
from numba.extending import intrinsic

TABLE_BITS_LOG2 = 6
TABLE_SIZE = 1 << TABLE_BITS_LOG2
LOWEST, HIGHEST = -708.0, 709.0  # the range of normal results; 0 and inf beyond
_ROUNDER = 6755399441055744.0  # 1.5 * 2**52: adding it rounds a double to a whole number
_ROUNDER_BITS = 0x4338000000000000
_P2, _P3, _P4, _P5 = 1.0 / 2.0, 1.0 / 6.0, 1.0 / 24.0, 1.0 / 120.0


def _constants() -> tuple[np.ndarray, float, float, float]:
    """The table's bits, 64 / ln 2, and ln 2 / 64 split so that ``m * high`` is exact."""
    with decimal.localcontext() as ctx:
        ctx.prec = 60
        ln2 = decimal.Decimal(2).ln()
        table = np.array([float(decimal.Decimal(2) ** (decimal.Decimal(j) / TABLE_SIZE))
                          for j in range(TABLE_SIZE)])
        step = ln2 / TABLE_SIZE
        mantissa, exponent = math.frexp(float(step))
        high = math.ldexp(math.floor(mantissa * 2**32) / 2**32, exponent)  # 32 bits
        low = float(step - decimal.Decimal(high))
        return table.view(np.int64), float(TABLE_SIZE / ln2), high, low


TABLE_BITS, _INV_STEP, _STEP_HIGH, _STEP_LOW = _constants()


@intrinsic
def _as_float(typingctx, bits):
    """Reinterpret an int64's bits as a float64 (no conversion)."""
    if not isinstance(bits, types.Integer):
        return None

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], context.get_value_type(types.float64))

    return types.float64(types.int64), codegen


@intrinsic
def _as_int(typingctx, value):
    """Reinterpret a float64's bits as an int64 (no conversion)."""
    if not isinstance(value, types.Float):
        return None

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], context.get_value_type(types.int64))

    return types.int64(types.float64), codegen


@numba.njit(inline="always", error_model="numpy")
def exp(x):  # pragma: no cover
    """``e**x`` for one double, in numba code (bitwise :func:`exp_array`)."""
    t = x * _INV_STEP + _ROUNDER
    whole = t - _ROUNDER
    r = (x - whole * _STEP_HIGH) - whole * _STEP_LOW
    r2 = r * r
    p = r + r2 * ((_P2 + r * _P3) + r2 * (_P4 + r * _P5))
    m = _as_int(t) - _ROUNDER_BITS
    scale = _as_float(TABLE_BITS[m & (TABLE_SIZE - 1)] + ((m >> TABLE_BITS_LOG2) << 52))
    e = scale + scale * p
    e = e if x > LOWEST else (0.0 if x <= LOWEST else x)  # NaN stays NaN
    return e if x < HIGHEST else (np.inf if x >= HIGHEST else x)


def exp_array(x: np.ndarray) -> np.ndarray:
    """``e**x`` elementwise, in numpy: the same operations as :func:`exp`, the same bits."""
    x = np.asarray(x, dtype=np.float64)
    with np.errstate(all="ignore"):
        t = x * _INV_STEP + _ROUNDER
        whole = t - _ROUNDER
        r = (x - whole * _STEP_HIGH) - whole * _STEP_LOW
        r2 = r * r
        p = r + r2 * ((_P2 + r * _P3) + r2 * (_P4 + r * _P5))
        m = t.view(np.int64) - _ROUNDER_BITS
        scale = (TABLE_BITS[m & (TABLE_SIZE - 1)] + ((m >> TABLE_BITS_LOG2) << 52)).view(
            np.float64)
        e = scale + scale * p
    e = np.where(x > LOWEST, e, np.where(x <= LOWEST, 0.0, x))  # NaN stays NaN
    return np.where(x < HIGHEST, e, np.where(x >= HIGHEST, np.inf, x))
