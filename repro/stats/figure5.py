"""The paper's Figure 5 for one run: the best controller's fu, age and sigma over time.

Drawn on a :class:`matplotlib.figure.Figure` (no pyplot), so no backend is chosen or needed.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyarrow as pa

RULES = ("none", "u0", "u1", "indiv", "coll")  # the rules of a run of one or two users
PLATEAU = 0.88  # the paper's estimate of the best fu short of going around the barrier


def rules_of(rules: list[str]) -> tuple[str, ...]:
    """The rule panel's levels: :data:`RULES`, with a user model's of each user of a crowd."""
    last = max([1, *(int(r[1:]) for r in rules if r[:1] == "u" and r[1:].isdigit())])
    return ("none", *(f"u{k}" for k in range(last + 1)), "indiv", "coll")


def _series(generations: pa.Table, name: str) -> np.ndarray:
    """A column as floats, its nulls (undefined diagnostics) as NaN."""
    return np.array([np.nan if v is None else v for v in generations.column(name).to_pylist()],
                    dtype=np.float64)


def plot(generations: pa.Table, *, barrier_y: float, path: Path, title: str) -> None:
    """The paper's Figure 5 (five stacked panels against virtual time), and what models know.

    The sixth panel shows, per generation, Spearman(sigma, x at T/2) over the population and
    the fraction of the population's pairs each model orders as its surrogate would.
    """
    from matplotlib.figure import Figure

    t = np.asarray(generations.column("time_s"))
    rules = generations.column("rule").to_pylist()
    none_above = np.asarray(generations.column("above_barrier")) == 0
    fig = Figure(figsize=(8, 11))
    axes = fig.subplots(6, 1, sharex=True, gridspec_kw={"height_ratios": [3, 2, 2, 1.5, 1, 2.5]})
    axes[0].step(t, generations.column("best_fu"), where="post", lw=1)
    axes[0].axhline(PLATEAU, color="red", ls=":", lw=1)
    axes[0].set_ylabel("fu")
    axes[1].step(t, generations.column("best_age"), where="post", lw=1)
    axes[1].set_ylabel("age")
    axes[2].step(t, generations.column("best_sigma"), where="post", lw=1)
    axes[2].set_ylabel("sigma")
    levels = rules_of(rules)
    axes[3].step(t, [levels.index(r) for r in rules], where="post", lw=1)
    axes[3].set_yticks(range(len(levels)), levels)
    axes[3].set_ylabel("model")
    axes[4].step(t, none_above.astype(int), where="post", lw=1)
    axes[4].set_yticks([0, 1], ["false", "true"])
    axes[4].set_ylabel(f"none past\ny={barrier_y:g}")
    axes[5].step(t, _series(generations, "spearman_sigma_x"), where="post", lw=1, color="k",
                 label="Spearman(sigma, x at T/2)")
    for name in ("u0", "u1", "coll"):
        values = _series(generations, f"agree_{name}")
        if np.isfinite(values).any():
            axes[5].step(t, values, where="post", lw=1, label=f"{name} agrees with its surrogate")
    axes[5].axhline(0.5, color="gray", ls=":", lw=1)
    axes[5].set_ylim(-1.05, 1.05)
    axes[5].set_ylabel("what the\nmodels know")
    axes[5].legend(fontsize=7, loc="lower left")
    axes[5].set_xlabel("virtual time (s)")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=100, metadata={"Software": None})


def distinct_best(generations: pa.Table, *, count: int) -> list[tuple[int, float, list[float]]]:
    """Up to ``count`` of the run's distinct best controllers, spread over its course.

    Returns (generation, time, weights) of each, the last generation's best always included.
    """
    ids = np.asarray(generations.column("best_id"))
    firsts = [k for k in range(len(ids)) if k == 0 or ids[k] != ids[k - 1]]
    picks = sorted({firsts[round(i)] for i in np.linspace(0, len(firsts) - 1, count)}
                   | {len(ids) - 1})[-count:]
    gen = generations.column("generation").to_pylist()
    time = generations.column("time_s").to_pylist()
    weights = generations.column("best_weights").to_pylist()
    return [(gen[k], time[k], weights[k]) for k in picks]
