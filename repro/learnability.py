"""Learning curves of the user models, offline: what a model trained on n answers knows.

A run is made again (it is a pure function of (config, seed)) and each logged generation's
population is read: its ids in the server's ranking (best first), and each controller's
features under every feature set studied (:mod:`repro.algo.features`) and its x at T/2. Then,
at every ``every``-th generation g, for each table size n and feature set:

1. the table holds the controllers the server would have shown by g: at the generations
   ``round(k g / n)``, k = 1..n, the fittest of that generation's population not yet in the
   table (the paper's newcomer rule); where that population is all in the table already, the
   fittest not in it of g's, then of each generation before g, latest first. Where fewer than
   n controllers were shown by g, there is no such table: g is left out of that size's mean;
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
import zipfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from repro.algo import diagnostics, features, models, preferences, score
from repro.algo.surrogates import CRITERIA
from repro.config import Config
from repro.errors import StoreError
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


def table_ids(pops: Populations, generation: int, n: int) -> list[int] | None:
    """The n controllers the server would have shown by ``generation`` (see the module).

    None where fewer than n distinct controllers were in the populations up to it.
    """
    chosen: list[int] = []
    for k in range(1, n + 1):
        at = round(k * generation / n)
        pick = next((c for c in pops.ranked[at].tolist() if c not in chosen), None)
        if pick is None:  # a population smaller than the table: the fittest of g's not taken,
            pick = next((c for h in range(generation, -1, -1)  # then of those before g
                         for c in pops.ranked[h].tolist() if c not in chosen), None)
        if pick is None:
            return None
        chosen.append(pick)
    return chosen


def agreement(pops: Populations, generation: int, n: int, feature_set: str, config: Config,
              *, strategy: str, rng: np.random.Generator) -> float:
    """A model of an n-controller table's agreement with its surrogate at ``generation``.

    NaN where no such table could be shown by then (:func:`table_ids`).
    """
    row, seen, x = pops.row, pops.seen[feature_set], pops.x_middle
    criterion = CRITERIA[strategy]
    table = preferences.UserTable(seen.shape[1])
    ids = table_ids(pops, generation, n)
    if ids is None:
        return math.nan
    for cid in ids:
        against = table.start_insertion(cid, seen[row[cid]])
        while against is not None:
            new_won = criterion.margin_x(x[row[cid]], x[row[against]]) >= 0.0
            against = table.record(new_won=new_won)
    trained = models.train_model(
        tables=[table.complete()], rng=rng,
        config=dataclasses.replace(config.models, features=feature_set))
    population = [row[c] for c in pops.ranked[generation].tolist()]
    q = score.pair_predictions(trained.params, seen[population])
    return diagnostics.pair_agreement(q, criterion.margins_x(x[population]))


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


def cache_path(place: Path, config: Config, run: Run, sets: Sequence[str]) -> Path:
    """Where ``run``'s populations under the feature sets ``sets`` are kept in ``place``.

    The name holds the config's hash and the sets (in a fixed order), so that a study of
    other sets or another config never reads populations that lack what it needs.
    """
    return place / (f"{run.name}-{config.sha256()[:12]}-"
                    f"{'+'.join(sorted(sets))}.npz")


def unreadable(path: Path, sets: Sequence[str]) -> str | None:
    """Why the populations at ``path`` cannot serve a study of ``sets`` (None: they can).

    Reads the file's list of arrays, not the arrays (a file cut short, not an archive, or
    one without a set's features is found; bytes changed inside an array are found on load).
    """
    try:
        data = np.load(path)
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as err:
        return f"{type(err).__name__}: {err}"
    if not isinstance(data, np.lib.npyio.NpzFile):  # a lone .npy array
        return "not an archive of arrays"
    with data:
        names = set(data.files)
    needed = {"index", "ranked", "ids", "x_middle", *(f"seen_{name}" for name in sets)}
    if missing := sorted(needed - names):
        return f"it lacks {', '.join(missing)}"
    return None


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
    """Read what :func:`save` wrote.

    Raises:
        StoreError: the file cannot be read whole (cut short, changed, not one of ours).
    """
    try:
        with np.load(path) as data:
            return Populations(index=int(data["index"]), ranked=data["ranked"],
                               ids=data["ids"], x_middle=data["x_middle"],
                               seen={key.removeprefix("seen_"): data[key] for key in data.files
                                     if key.startswith("seen_")})
    except (OSError, ValueError, EOFError, KeyError, TypeError,
            zipfile.BadZipFile) as err:
        raise StoreError(f"the populations at {path} cannot be read ({type(err).__name__}: "
                         f"{err}); remove the file to make them again") from None


def markdown(points: Sequence[Point], *, sizes: Sequence[int]) -> str:
    """The curve as a Markdown table: a row per feature set, a column per table size.

    A point of no run (no generation studied had shown that many controllers) is ``-``.
    """
    sets = list(dict.fromkeys(p.feature_set for p in points))
    at = {(p.feature_set, p.n): p for p in points}
    lines = ["| features | " + " | ".join(f"n = {n}" for n in sizes) + " |",
             "|---|" + "---|" * len(sizes)]
    for name in sets:
        cells = [f"{at[name, n].mean:.2f} [{at[name, n].low:.2f}, {at[name, n].high:.2f}]"
                 if at[name, n].runs else "-" for n in sizes]  # "-": no table that large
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
