"""Learning curves of the user models, offline: what a model trained on n answers knows.

A run is made again (it is a pure function of (config, seed)) and each logged generation's
population is read: its ids in the server's ranking (best first), and each controller's
features under every feature set studied (:mod:`repro.algo.features`) and its x at T/2. Then,
at every ``every``-th generation g, for each table size n and feature set:

1. the table holds the controllers the server would have shown by g: at the generations
   ``round(k g / n)``, k = 1..n, the fittest of that generation's population not yet in the
   table (the paper's newcomer rule);
2. each is inserted as the server inserts it (a binary search from the highest score, the
   surrogate of user 0 answering every question, the rest filled in by transitivity);
3. a model is trained on the table as the server trains one (the profile's rule: its sweep
   cap, errors and validation), from a models stream of its own;
4. its agreement with the surrogate over the pairs of the population at g is measured
   (:func:`repro.algo.diagnostics.pair_agreement`): 0.5 is chance, 1.0 a perfect model.

A run's curve is the mean over its generations; the study's is the mean over runs with a 95%
t-interval across runs (generations of one run are not independent).
"""

from __future__ import annotations

import dataclasses
import functools
import io
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from repro.algo import diagnostics, features, models, preferences, score
from repro.algo.surrogates import Surrogate
from repro.config import Config
from repro.events import simulate
from repro.experiment import USERS, Run
from repro.files import write_atomic
from repro.stats.significance import t_interval


@dataclass(frozen=True)
class Populations:
    """What a study reads of one run: each generation's ranking, each controller's features.

    Attributes:
        index: the run's index.
        ranked: G x N ids, each logged generation's population best first.
        ids: the ids of every controller that was in a logged population, ascending.
        x_middle: their x at T/2, in the order of ``ids``.
        seen: per feature set, their features (len(ids) x F).
    """

    index: int
    ranked: np.ndarray
    ids: np.ndarray
    x_middle: np.ndarray
    seen: dict[str, np.ndarray]

    @functools.cached_property
    def row(self) -> dict[int, int]:
        """Each id's row in ``x_middle`` and ``seen``."""
        return {int(c): k for k, c in enumerate(self.ids)}


def populations(config: Config, run: Run, sets: Sequence[str]) -> Populations:
    """Make ``run`` again and read each logged generation's population."""
    ranked: list[list[int]] = []
    found: dict[int, tuple[float, dict[str, np.ndarray]]] = {}
    settings = {name: dataclasses.replace(config.models, features=name) for name in sets}

    def observe(server) -> None:
        ranked.append(server.ranked_ids())
        for cid in ranked[-1]:
            if cid not in found:
                behavior = server.evaluated[cid][0]
                found[cid] = (behavior.x_middle,
                              {name: features.of(behavior, m) for name, m in settings.items()})

    simulate(config, run, observe=observe)
    ids = np.array(sorted(found), dtype=np.int64)
    return Populations(
        index=run.index, ranked=np.array(ranked, dtype=np.int64), ids=ids,
        x_middle=np.array([found[c][0] for c in ids]),
        seen={name: np.array([found[c][1][name] for c in ids]) for name in sets})


def table_ids(pops: Populations, generation: int, n: int) -> list[int]:
    """The n controllers the server would have shown by ``generation`` (see the module)."""
    chosen: list[int] = []
    for k in range(1, n + 1):
        at = round(k * generation / n)
        pick = next((c for c in pops.ranked[at].tolist() if c not in chosen), None)
        if pick is None:  # a population smaller than the table: the fittest of g's not taken
            pick = next(c for c in pops.ranked[generation].tolist() if c not in chosen)
        chosen.append(pick)
    return chosen


def agreement(pops: Populations, generation: int, n: int, feature_set: str, config: Config,
              *, strategy: str, rng: np.random.Generator) -> float:
    """A model of an n-controller table's agreement with its surrogate at ``generation``."""
    row, seen, x = pops.row, pops.seen[feature_set], pops.x_middle
    surrogate = Surrogate(strategy)
    table = preferences.UserTable(seen.shape[1])
    for cid in table_ids(pops, generation, n):
        against = table.start_insertion(cid, seen[row[cid]])
        while against is not None:
            new_won = surrogate.prefers_x(x[row[cid]], x[row[against]])
            against = table.record(new_won=new_won)
    trained = models.train_model(
        tables=[table.complete()], rng=rng,
        config=dataclasses.replace(config.models, features=feature_set))
    population = [row[c] for c in pops.ranked[generation].tolist()]
    q = score.pair_predictions(trained.params, seen[population])
    return diagnostics.pair_agreement(q, x[population], strategy=strategy)


@dataclass(frozen=True)
class Point:
    """One feature set at one table size: the mean over runs and its 95% interval."""

    feature_set: str
    n: int
    runs: int
    mean: float
    low: float
    high: float


def made(config: Config, run: Run, sets: Sequence[str], path: Path) -> Path:
    """Make ``run`` again, save its populations to ``path``; the path (for a worker)."""
    save(populations(config, run, sets), path)
    return path


def means_of(path: Path, config: Config, **study: object) -> dict[tuple[str, int], float]:
    """:func:`run_means` of the populations saved at ``path`` (for a worker)."""
    return run_means(load(path), config, **study)


def run_means(pops: Populations, config: Config, *, condition: str, sets: Sequence[str],
              sizes: Sequence[int], every: int) -> dict[tuple[str, int], float]:
    """One run's mean agreement over its studied generations, per (feature set, n).

    A pure function of its arguments: each training draws from a stream of its own.
    """
    strategy = USERS[condition][0]
    means = {}
    for s, name in enumerate(sets):
        for n in sizes:
            values = [agreement(pops, g, n, name, config, strategy=strategy,
                                rng=np.random.default_rng([pops.index, g, n, s]))
                      for g in range(every, len(pops.ranked), every)]
            values = [v for v in values if not math.isnan(v)]
            means[name, n] = float(np.mean(values)) if values else math.nan
    return means


def curve(by_run: Sequence[dict[tuple[str, int], float]], *, sets: Sequence[str],
          sizes: Sequence[int]) -> list[Point]:
    """Every (feature set, n) point: the mean over runs and its 95% t-interval."""
    return [_point(name, n, [m[name, n] for m in by_run if not math.isnan(m[name, n])])
            for name in sets for n in sizes]


def _point(name: str, n: int, per_run: list[float]) -> Point:
    values = np.array(per_run)
    if values.size < 2 or np.ptp(values) == 0:
        low = high = float(values.mean()) if values.size else math.nan
    else:
        low, high = t_interval(values)
    return Point(name, n, int(values.size), float(values.mean()) if values.size else math.nan,
                 max(low, 0.0), min(high, 1.0))


def save(pops: Populations, path: Path) -> None:
    """Write one run's populations to ``path`` (NumPy's .npz), whole or not at all."""
    buffer = io.BytesIO()
    np.savez(buffer, index=pops.index, ranked=pops.ranked, ids=pops.ids, x_middle=pops.x_middle,
             **{f"seen_{name}": value for name, value in pops.seen.items()})
    write_atomic(path, buffer.getvalue())


def load(path: Path) -> Populations:
    """Read what :func:`save` wrote."""
    with np.load(path) as data:
        return Populations(index=int(data["index"]), ranked=data["ranked"], ids=data["ids"],
                           x_middle=data["x_middle"],
                           seen={key.removeprefix("seen_"): data[key] for key in data.files
                                 if key.startswith("seen_")})


def markdown(points: Sequence[Point], *, sizes: Sequence[int]) -> str:
    """The curve as a Markdown table: a row per feature set, a column per table size."""
    sets = list(dict.fromkeys(p.feature_set for p in points))
    at = {(p.feature_set, p.n): p for p in points}
    lines = ["| features | " + " | ".join(f"n = {n}" for n in sizes) + " |",
             "|---|" + "---|" * len(sizes)]
    for name in sets:
        cells = [f"{at[name, n].mean:.2f} [{at[name, n].low:.2f}, {at[name, n].high:.2f}]"
                 for n in sizes]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def csv_text(points: Sequence[Point]) -> str:
    """The curve as CSV, a row per point."""
    rows = ["features,n,runs,mean,low,high"]
    rows += [f"{p.feature_set},{p.n},{p.runs},{p.mean!r},{p.low!r},{p.high!r}" for p in points]
    return "\n".join(rows) + "\n"


def figure_png(points: Sequence[Point], *, title: str) -> bytes:
    """Agreement against table size, a line per feature set, chance and a perfect model."""
    from repro.stats.plots import figure, png_bytes

    with figure(width=6.4, height=4.2) as (fig, (ax,)):
        for name in dict.fromkeys(p.feature_set for p in points):
            line = [p for p in points if p.feature_set == name]
            n = [p.n for p in line]
            ax.plot(n, [p.mean for p in line], marker="o", label=name)
            ax.fill_between(n, [p.low for p in line], [p.high for p in line], alpha=0.2)
        ax.axhline(0.5, color="grey", linestyle="--", label="chance")
        ax.axhline(1.0, color="black", linestyle=":", label="perfect model")
        ax.set_xscale("log", base=2)
        ax.set_xlabel("table size n (controllers the user has placed)")
        ax.set_ylabel("agreement with the user on the population's pairs")
        ax.set_ylim(0.3, 1.02)
        ax.set_title(title, fontsize=10)
        ax.legend(fontsize=8, loc="lower right")
        return png_bytes(fig)
