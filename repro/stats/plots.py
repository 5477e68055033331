"""Deterministic matplotlib figures: default style, no pyplot state, PNGs without a timestamp."""

from __future__ import annotations

import contextlib
import io
from collections.abc import Iterator
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # matplotlib (about 1 s) is imported when a figure is drawn
    from matplotlib.figure import Figure


@contextlib.contextmanager
def figure(*, width: float, height: float, ncols: int = 1,
           nrows: int = 1) -> Iterator[tuple[Figure, list]]:
    """Yield a new figure and its axes, row by row, in matplotlib's default style (any rc)."""
    import matplotlib.style
    from matplotlib.figure import Figure

    with matplotlib.style.context("default"):
        fig = Figure(figsize=(width, height), layout="constrained")
        yield fig, list(fig.subplots(nrows, ncols, squeeze=False).flat)


def png_bytes(fig: Figure) -> bytes:
    """``fig`` as a PNG with fixed resolution and no software/time metadata."""
    import matplotlib.style

    buffer = io.BytesIO()
    with matplotlib.style.context("default"):
        fig.savefig(buffer, format="png", dpi=100, metadata={"Software": None})
    return buffer.getvalue()
