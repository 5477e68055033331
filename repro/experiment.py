"""The experiment's vocabulary, on the ground floor: its conditions, a run's key, its logs.

- :data:`USERS` (and :data:`CONDITIONS`, its keys): the paper's three conditions and the
  surrogate rule of each of their users; :func:`users`, the same with a crowd of users
  (``clients.users``); every other module reads the conditions from here.
- :class:`Cell`: a profile at a cadence, what a table or a sweep point is made of, and the
  config its runs run with (:meth:`Cell.config`); :class:`Run`: a cell, a condition and a run
  index, checked once when made, the one record of a run: its seed
  (:meth:`Run.seed_sequence`), its place (:meth:`Run.place`, :meth:`Run.result_file`) and the
  run a place names (:meth:`Run.at`, :meth:`Run.saved_at`), its sort order (:attr:`Run.order`),
  and whether a provenance or a summary row is its (:meth:`Run.named_in`,
  :meth:`Run.summarised_in`; :meth:`Run.of_row`). File names: :mod:`repro.names`; a tree's
  listings: :mod:`repro.layout`.
- :data:`SCHEMAS`, a run's logs (its one-row summary: :mod:`repro.summary`), the contract
  between a run, the store and the statistics. ``endings`` is kept only with
  ``run.log_endings``: a row per controller that had ended its evaluation past the barrier
  line and left the population in a generation step, with the dominator nearest to it (the
  least fit of those that dominated it; none when the whole population was non-dominated and
  it was the least fit survivor, replaced by the random genome).

Words: the *run index* is the ``seed=NNNN`` of a run's place and ``--seed`` on the command
line; the run's *seed* is the ``SeedSequence`` of :meth:`Run.seed_sequence`, whose entropy words
(:meth:`Run.entropy`) a run records under the provenance key ``seed``; the *generators* are the
named streams :func:`repro.seeding.streams` derives from it. The seed key holds the cadence, so
runs at different cadences draw independent random numbers (no common random numbers across a
sweep): each cadence's runs are a sample of their own, and a sweep adds cadences to a root
without changing the runs already there.
"""

from __future__ import annotations

import contextlib
import functools
import math
import zlib
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from repro.config import MAX_SECONDS, ConfigError, check_name
from repro.errors import StoreError
from repro.names import CADENCE_PREFIX, PLACE_NAME, RESULT_SUFFIX, SEED_PREFIX

if TYPE_CHECKING:
    from repro.config import ClientConfig, Config

USERS = {  # each condition's users, by the rule of their surrogate (repro.algo.surrogates)
    "single": ("rightmost",),
    "allied": ("rightmost", "rightmost"),
    "opposing": ("rightmost", "leftmost"),
}
CONDITIONS = tuple(USERS)


def users(condition: str, clients: ClientConfig) -> tuple[str, ...]:
    """Each user's surrogate rule in ``condition``: :data:`USERS`, or a crowd of them.

    ``clients.users`` users in the allied condition (all rightmost) and in the opposing one
    (``clients.opposing_users`` of them leftmost, last); one in the single condition. At the
    switches' defaults (2 and 1) these are :data:`USERS`.
    """
    if condition == "single":
        return USERS["single"]
    leftmost = clients.opposing_users if condition == "opposing" else 0
    return ("rightmost",) * (clients.users - leftmost) + ("leftmost",) * leftmost
MAX_RUNS = 1_000_000  # run indices are 0 .. MAX_RUNS - 1
MIN_CADENCE_S = 1e-3


class RunError(ConfigError):
    """A run's key is malformed (an unknown condition, an index or cadence out of range)."""


def format_cadence(cadence_s: float) -> str:
    """Return the canonical text of a cadence in a directory name: ``60``, ``7.5``."""
    return np.format_float_positional(float(cadence_s), trim="-")


def check_cadence(cadence_s: object) -> float:
    """Return a cadence as a float if it is finite and in range, else raise :class:`RunError`."""
    if isinstance(cadence_s, bool) or not isinstance(cadence_s, int | float) \
            or not math.isfinite(cadence_s) or not MIN_CADENCE_S <= cadence_s <= MAX_SECONDS:
        raise RunError(f"a cadence is a number of seconds in [{MIN_CADENCE_S:g}, "
                       f"{MAX_SECONDS:g}], got {cadence_s!r}")
    return float(cadence_s)


@dataclass(frozen=True)
class Cell:
    """A profile at a cadence: what a table or a sweep point is made of, checked when made.

    Every run of a cell runs with one config, the profile's at the cell's cadence
    (:meth:`config`); the cadence is held here and in that config, nowhere else.
    """

    profile: str
    cadence_s: float

    def __post_init__(self) -> None:  # noqa: D105
        try:
            check_name(self.profile, "a profile name")
        except ConfigError as err:
            raise RunError(str(err)) from None
        object.__setattr__(self, "cadence_s", check_cadence(self.cadence_s))

    @classmethod
    def of(cls, config: Config) -> Cell:
        """The cell of ``config``: its name and cadence."""
        return cls(config.name, config.clients.cadence_s)

    def place(self, root: str | Path) -> Path:
        """The directory holding every run (or result) of this cell under ``root``."""
        return Path(root) / self.profile / f"{CADENCE_PREFIX}{format_cadence(self.cadence_s)}"

    def config(self, config: Config) -> Config:
        """Return ``config`` at this cell's cadence; its profile must be this cell's."""
        if config.name != self.profile:
            raise RunError(f"run of profile {self.profile!r} given config {config.name!r}")
        if config.clients.cadence_s == self.cadence_s:
            return config
        return config.replace(**{"clients.cadence_s": self.cadence_s})


@dataclass(frozen=True)
class Run:
    """One run: a cell, a condition and a run index, validated when made."""

    cell: Cell
    condition: str
    index: int

    def __post_init__(self) -> None:  # noqa: D105
        if not isinstance(self.cell, Cell):
            raise RunError(f"a run's cell is a Cell, got {self.cell!r}")
        if self.condition not in CONDITIONS:
            raise RunError(f"unknown condition {self.condition!r} "
                           f"(known: {', '.join(CONDITIONS)})")
        if isinstance(self.index, bool) or not isinstance(self.index, int | np.integer) \
                or not 0 <= self.index < MAX_RUNS:
            raise RunError(f"run index must be >= 0 and < {MAX_RUNS}, got {self.index!r}")
        object.__setattr__(self, "index", int(self.index))

    @classmethod
    def of(cls, config: Config, condition: str, index: int) -> Run:
        """Return run ``index`` of ``condition`` in the cell of ``config``."""
        return cls(Cell.of(config), condition, index)

    @classmethod
    def of_row(cls, row: Mapping[str, object]) -> Run:
        """The run a summary row says it is (:class:`RunError` if it names none)."""
        return cls(Cell(row["profile"], row["cadence_s"]), row["condition"], row["index"])

    @classmethod
    def at(cls, place: str | Path) -> Run:
        """The run a run directory's place names, from its last four parts.

        Raises:
            StoreError: the place is not the canonical place of a run (e.g. ``seed=00017``).
        """
        place = Path(place)
        *_, profile, cadence, condition, name = ("",) * 4 + place.parts
        match = PLACE_NAME.fullmatch(name)
        try:
            if not (match and cadence.startswith(CADENCE_PREFIX)):
                raise ValueError
            run = cls(Cell(profile, float(cadence.removeprefix(CADENCE_PREFIX))), condition,
                      int(match[1]))
        except (ValueError, RunError):
            raise StoreError(f"{place} is not a run's place") from None
        if run.place(place.parents[3]) != place:
            raise StoreError(f"{place} is not a run's place (that is {run.name}): a copy "
                             f"under another name would count twice; move it away")
        return run

    @classmethod
    def saved_at(cls, file: str | Path) -> Run:
        """The run a result file's place names (as :meth:`at`)."""
        file = Path(file)
        with contextlib.suppress(StoreError):
            if file.suffix == RESULT_SUFFIX:
                return cls.at(file.with_suffix(""))
        raise StoreError(f"{file} is not a result's place")

    @property
    def profile(self) -> str:
        """The cell's profile."""
        return self.cell.profile

    @property
    def cadence_s(self) -> float:
        """The cell's cadence."""
        return self.cell.cadence_s

    @property
    def name(self) -> str:
        """The last part of this run's place: ``seed=<NNNN>``."""
        return f"{SEED_PREFIX}{self.index:04d}"

    @property
    def order(self) -> tuple[int, int]:
        """Where this run sorts among its cell's, as every table lists them: condition, index."""
        return order(self.condition, self.index)

    def place(self, root: str | Path) -> Path:
        """This run's directory under a runs root."""
        return self.cell.place(root) / self.condition / self.name

    def result_file(self, results: str | Path) -> Path:
        """The file holding this run's summary under a results root."""
        return self.cell.place(results) / self.condition / f"{self.name}{RESULT_SUFFIX}"

    def config(self, config: Config) -> Config:
        """Return the config this run runs with (:meth:`Cell.config`)."""
        return self.cell.config(config)

    def seed_sequence(self) -> np.random.SeedSequence:
        """Return this run's SeedSequence (rebuildable alone)."""
        words = [zlib.crc32(self.profile.encode()), CONDITIONS.index(self.condition),
                 round(self.cadence_s * 1000), self.index]
        return np.random.SeedSequence(words)

    def entropy(self) -> str:
        """Return the seed's entropy words as a run records them: ``"w1,w2,w3,w4"``."""
        return ",".join(str(w) for w in self.seed_sequence().entropy)

    def named_in(self, provenance: Mapping[str, str]) -> bool:
        """Whether a provenance records this run's condition and index (not another run's)."""
        return (provenance.get("condition"), provenance.get("index")) == (self.condition,
                                                                          str(self.index))

    def summarised_in(self, row: Mapping[str, object]) -> bool:
        """Whether a summary row names this run (its profile, cadence, condition and index)."""
        return (row["profile"], row["cadence_s"], row["condition"], row["index"]) == (
            self.profile, self.cadence_s, self.condition, self.index)


def order(condition: str, index: int) -> tuple[int, int]:
    """The sort key of a run (or its summary row) in a cell: condition in paper order, index."""
    return CONDITIONS.index(condition), index


@functools.cache
def _schemas() -> dict:
    """The logs' schemas, built at first use: pyarrow is imported only then."""
    import pyarrow as pa

    schemas = {
        "generations": pa.schema([
            ("generation", pa.int64()), ("time_s", pa.float64()), ("best_id", pa.int64()),
            ("best_fu", pa.float64()), ("best_sigma", pa.float64()),
            ("best_fitness", pa.float64()), ("best_age", pa.int64()), ("best_max_y", pa.float64()),
            ("rule", pa.string()), ("above_barrier", pa.int64()), ("ended_above", pa.int64()),
            ("front_size", pa.int64()), ("evaluations", pa.int64()),
            ("spearman_sigma_x", pa.float64()), ("agree_u0", pa.float64()),
            ("agree_u1", pa.float64()), ("agree_coll", pa.float64()),
            ("best_weights", pa.list_(pa.float64())),
        ]),
        "preferences": pa.schema([
            ("time_s", pa.float64()), ("user", pa.int64()), ("new_id", pa.int64()),
            ("against_id", pa.int64()), ("winner_id", pa.int64()), ("inferred", pa.int64()),
            ("new_x_middle", pa.float64()), ("new_max_y", pa.float64()),
            ("against_x_middle", pa.float64()), ("against_max_y", pa.float64()),
        ]),
        "endings": pa.schema([
            ("generation", pa.int64()), ("holder_id", pa.int64()), ("holder_fu", pa.float64()),
            ("holder_sigma", pa.float64()), ("holder_age", pa.int64()),
            ("dominators", pa.int64()), ("dominators_ended", pa.int64()),
            ("nearest_id", pa.int64()), ("nearest_fu", pa.float64()),
            ("nearest_sigma", pa.float64()), ("nearest_age", pa.int64()),
            ("nearest_ended", pa.bool_()), ("holders_kept", pa.int64()),
        ]),
        "models": pa.schema([
            ("time_s", pa.float64()), ("model", pa.string()), ("controllers", pa.int64()),
            ("entries", pa.int64()), ("sweeps", pa.int64()), ("updates", pa.int64()),
            ("checks", pa.int64()), ("success", pa.bool_()), ("error", pa.float64()),
        ]),
    }
    return schemas


def __getattr__(name: str) -> object:
    """:data:`SCHEMAS`, made at first use (PEP 562).

    A process that never reads or writes a table (a worker of evaluations, ``repro --help``)
    then never imports pyarrow: about 50 MB resident and 50 ms less.
    """
    if name == "SCHEMAS":
        return _schemas()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
