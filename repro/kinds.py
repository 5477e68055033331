"""The names of each kind of thing a config chooses, on the ground floor, and their registries.

A :class:`Kind` declares the names of one kind (the teachers, the timings, ...) here, below
:mod:`repro.config`, whose choices they are; the module that implements the kind binds one
object to each name (:meth:`Kind.registry`), and binding refuses any other set of names. A
:class:`Registry` is a dict that refuses a name it does not hold where it is looked up
(:class:`UnknownName`), so no name falls through to a default.

Adding one of a kind: its name here, its object in its module's registry.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import TypeVar

from repro.errors import ReproError

T = TypeVar("T")


class UnknownName(ReproError, ValueError):
    """A name that no registry of its kind holds."""


class Registry(dict[str, T]):
    """A kind's names, each to its object: looking up another name raises ``error``."""

    def __init__(self, kind: str, entries: Mapping[str, T],
                 error: type[Exception] = UnknownName) -> None:
        super().__init__(entries)
        self.kind, self.error = kind, error

    def __missing__(self, name: str) -> T:
        raise self.error(f"unknown {self.kind} {name!r} (known: {', '.join(self)})")


@dataclass(frozen=True)
class Kind:
    """One kind: what it is called in a message, and its names in the order a config lists them."""

    kind: str
    names: tuple[str, ...]

    def registry(self, entries: Mapping[str, T]) -> Registry[T]:
        """The registry of this kind's objects, one for each of its names."""
        if tuple(entries) != self.names:
            raise TypeError(f"the {self.kind} registry holds {tuple(entries)}, not {self.names}")
        return Registry(self.kind, entries)


TEACHERS = Kind("teacher", ("exact", "stochastic", "mistake", "skip", "equal"))  # algo.teachers
TIMINGS = Kind("timing", ("fixed", "exponential", "lognormal"))  # repro.events.timings
FEATURE_SETS = Kind("feature set", ("paper", "pose", "sensors_series", "pose_series"))  # features
ENGINES = Kind("engine", ("pybullet", "ode"))  # repro.physics.simulation
ARITHMETICS = Kind("arithmetic", ("libm", "portable"))  # repro.algo.models
SCORE_SOURCES = Kind("score source", ("models", "oracle", "graded_oracle", "constant"))  # score
CRITERIA = Kind("surrogate strategy", ("rightmost", "leftmost"))  # repro.algo.surrogates
