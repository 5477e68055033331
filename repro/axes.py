"""What a sweep varies: its axes, and the profile of each point along one.

The cadence is a run's own key (``cadence=<s>`` directories under one profile); every other
axis is a config switch, so each of its points is a profile of its own, named after the base
profile, the axis and the value (``code-users-4``): its runs have their own seeds and places,
and the base profile's runs are left as they are. A point's config is the base config with
that one key changed; its sha256 is recorded with each of its runs, as every run's is.

The point that is the base experiment itself is the base profile, runs and all: the key at
the base's own value (``users = 2`` of a two-user profile), or an axis of a teacher or a timing
at the paper's value where the base's teacher or timing is the paper's (a mistaken teacher of
epsilon 0 is an exact one, a lognormal timing of cv 0 a fixed one).

A crowd of one is the single condition: the users axis at 1 is the base profile's single runs,
standing for each condition the axis changes (:meth:`Axis.condition_at`); no config with one
user in a two-user condition is made, so no run's identity changes.
"""

from __future__ import annotations

import dataclasses
import textwrap
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from repro.config import Config, ConfigError, check_name
from repro.experiment import CONDITIONS, format_cadence
from repro.kinds import Registry


class AxisError(ConfigError):
    """A sweep's axis or one of its values is not one a config can take."""


@dataclass(frozen=True)
class Axis:
    """One thing a sweep varies.

    Attributes:
        name: the axis on the command line (``repro sweep <name>``).
        key: the config key it sets.
        label: the x axis of its figure.
        log: whether its trend is fitted (and drawn) against log2 of the value.
        paper: the paper's value, marked on the figure (None: the paper has none).
        sets: what else each point sets, so that the key means something: the teacher or the
            timing it belongs to (``epsilon`` is a ``mistake`` teacher's). At the paper's value
            that teacher or timing is the paper's own.
        needs: the values one of the base config's keys must have (the ``threshold`` is a
            ``skip`` or an ``equal`` teacher's: the user says which).
        conditions: the conditions the key changes, and so a sweep's by default (the crowd's
            size is not the single condition's: it has one user).
        of_runs: the key is part of a run's own key (the cadence): every point is a run of the
            base profile, in seconds. Everything an axis says differently for it is said here.
        single_at: the value at which each condition it changes has one user, and so is the
            single condition: that point is the base profile's single runs (None: no such value).
    """

    name: str
    key: str
    label: str
    log: bool
    paper: float | None = None
    sets: tuple[tuple[str, str], ...] = ()
    needs: tuple[str, tuple[str, ...]] | None = None
    conditions: tuple[str, ...] = CONDITIONS
    of_runs: bool = False
    single_at: float | None = None

    @property
    def column(self) -> str:
        """The first column of ``sweep.csv``."""
        return "cadence_s" if self.of_runs else self.name

    @property
    def noun(self) -> str:
        """What one of its values is called: ``cadence`` or ``point``."""
        return "cadence" if self.of_runs else "point"

    @property
    def unit(self) -> str:
        """What follows a value in a table's header: ``" s"`` or nothing."""
        return " s" if self.of_runs else ""

    def title(self, profile: str) -> str:
        """The sweep table's heading."""
        name = "Cadence sweep" if self.of_runs else f"Sweep of {self.name} ({self.key})"
        return f"{name}: profile `{profile}`"

    def figure_title(self, profile: str) -> str:
        """The sweep figure's title."""
        name = "cadence sweep" if self.of_runs else f"sweep of {self.name}"
        return f"{name}, profile {profile}"

    def xlabel(self, *, marked: bool) -> str:
        """The figure's x label, in lines a panel shows whole; ``marked``: the paper's value."""
        paper = f"; dotted: the paper's {self.text(self.paper)}{self.unit}" if marked else ""
        return textwrap.fill(self.label + paper, XLABEL_WIDTH)

    def at(self, value: float) -> str:
        """A value in a sentence: ``60 s``, ``users = 4``."""
        return f"{self.text(value)} s" if self.of_runs else f"{self.name} = {self.text(value)}"

    def text(self, value: float) -> str:
        """A value as a place and a table show it: ``60``, ``0.1``, ``4`` (as a cadence's)."""
        return format_cadence(value)

    def point(self, config: Config, value: float) -> Config:
        """The config of the point at ``value``: its key set, and a name of its own.

        The cadence is a run's own key, so its points keep the base profile's name; so does
        the point that is the base experiment itself (the module's docstring): it is the base.
        So is the point at :attr:`single_at`, whose runs are the base's single ones.

        Raises:
            AxisError: the value is not one the key takes, or the name would be too long.
        """
        if self.is_single(value):
            return config
        key_value = int(value) if self.key in INTEGER_KEYS and float(value).is_integer() \
            else float(value)
        if self.needs is not None:
            key, allowed = self.needs
            if _value(config, key) not in allowed:
                raise AxisError(f"the {self.name} axis needs {key} = {' or '.join(allowed)} "
                                f"(e.g. --set {key}={allowed[0]},name=...)")
        changes = {**dict(self.sets), self.key: key_value}
        if self._is_base(config, value, changes):
            return config
        if not self.of_runs:
            name = f"{config.name}-{self.name}-{self.text(value)}"
            try:
                check_name(name, "a sweep point's profile name")
            except ConfigError as err:
                raise AxisError(f"{err} (shorten the profile's name)") from None
            changes["name"] = name
        try:
            return config.replace(**changes)
        except ConfigError as err:
            raise AxisError(f"{self.name} = {value:g}: {err}") from None

    def is_single(self, value: float) -> bool:
        """Whether the point at ``value`` is the single condition (a crowd of one)."""
        return value == self.single_at

    def condition_at(self, value: float, condition: str) -> str:
        """The condition whose runs stand for ``condition`` at ``value`` (one user: single)."""
        return "single" if self.is_single(value) else condition

    def conditions_at(self, value: float, conditions: Sequence[str]) -> list[str]:
        """The conditions whose runs make the point at ``value`` of ``conditions``, each once."""
        return list(dict.fromkeys(self.condition_at(value, c) for c in conditions))

    def _is_base(self, config: Config, value: float, changes: dict) -> bool:
        """Whether the point at ``value``, made by ``changes``, is the base experiment."""
        if self.of_runs:
            return False
        try:
            if config.replace(**changes) == config:
                return True
        except ConfigError:
            return False  # the value is refused below, with its point's name
        return bool(self.sets) and value == self.paper and all(
            _value(config, key) == _paper_value(config, key) for key, _ in self.sets)

    def sweep_dir(self, root: str | Path, profile: str) -> Path:
        """Where a sweep of ``profile`` along this axis goes under a root."""
        place = Path(root) / profile
        return place if self.of_runs else place / f"sweep-{self.name}"


def _value(config: Config, key: str):
    """A config's value of a dotted key (``clients.teacher``)."""
    section, name = key.split(".")
    return getattr(getattr(config, section), name)


def _paper_value(config: Config, key: str):
    """A study switch's default, the value every run had before it existed (the paper's)."""
    section, name = key.split(".")
    return next(f.default for f in dataclasses.fields(getattr(config, section)) if f.name == name)


XLABEL_WIDTH = 48  # characters: the widest x label a panel of a sweep's figure shows whole
INTEGER_KEYS = {"clients.users", "clients.opposing_users"}
AXES = Registry("axis", {axis.name: axis for axis in (
    Axis("cadence", "clients.cadence_s", "cadence (s)", log=True, paper=60.0, of_runs=True),
    Axis("users", "clients.users", "users in a two-user condition", log=True, paper=2.0,
         conditions=("allied", "opposing"), single_at=1.0),
    Axis("opposing_users", "clients.opposing_users", "leftmost users of the opposing condition",
         log=False, paper=1.0, conditions=("opposing",)),
    Axis("epsilon", "clients.teacher_epsilon", "a mistaken teacher's chance of a flipped answer",
         log=False, paper=0.0, sets=(("clients.teacher", "mistake"),)),
    Axis("beta", "clients.teacher_beta", "a stochastic teacher's rationality beta (per metre)",
         log=True, sets=(("clients.teacher", "stochastic"),)),
    Axis("threshold", "clients.teacher_threshold_m", "the teacher's threshold (m)", log=False,
         needs=("clients.teacher", ("skip", "equal"))),
    Axis("cv", "clients.timing_cv", "coefficient of variation of the time between answers "
         "(lognormal)", log=False, paper=0.0, sets=(("clients.timing", "lognormal"),)),
    Axis("leave", "clients.leave_s", "when each user leaves (s; 0: never)", log=False),
)}, error=AxisError)
