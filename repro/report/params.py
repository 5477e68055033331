"""A block's ``KEY=VALUE`` words, read by type; a word no reader asked for is refused."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from repro.config import Config
from repro.errors import ReproError

_REQUIRED = object()


class Params:
    """The parameters of one block, read once each; :meth:`done` refuses the rest.

    Args:
        given: the block's words.
        top: the repository's top: paths (``results=``, a ``.toml`` profile) are under it.
        memo: what one report has read already, shared by its blocks (a table read once).
    """

    def __init__(self, given: dict[str, str], top: Path, memo: dict | None = None) -> None:
        self._given = dict(given)
        self._read: set[str] = set()
        self.top = top
        self.memo = {} if memo is None else memo

    def text(self, key: str, default: object = _REQUIRED) -> str:
        """The word ``key`` as written (``default`` without it; none: it is required)."""
        self._read.add(key)
        if key in self._given:
            return self._given[key]
        if default is _REQUIRED:
            raise ReproError(f"it needs {key}=...")
        return default  # type: ignore[return-value]

    def _parsed(self, key: str, default: object, parse: Callable[[str], object],
                fault: str) -> object:
        """``key`` read by ``parse``; a default not given as text is kept as it is.

        A ``ValueError`` of ``parse`` is one error: ``KEY=VALUE`` then ``fault``.
        """
        value = self.text(key, default)
        if not isinstance(value, str):
            return value
        try:
            return parse(value)
        except ValueError:
            raise ReproError(f"{key}={value} {fault}") from None

    def whole(self, key: str, default: object = _REQUIRED) -> int:
        """``key`` as a positive whole number."""
        return self._parsed(key, default, _positive_whole, "is not a positive whole number")

    def number(self, key: str, default: object = _REQUIRED) -> float | None:
        """``key`` as a number (``60``, ``7.5``)."""
        return self._parsed(key, default, float, "is not a number")

    def numbers(self, key: str, default: object = _REQUIRED) -> list[float] | None:
        """``key`` as comma-separated numbers (``15,30,60``)."""
        return self._parsed(key, default, lambda v: [float(x) for x in v.split(",")],
                            "is not comma-separated numbers")

    def names(self, key: str, default: object = _REQUIRED) -> list[str] | None:
        """``key`` as comma-separated words (``single,allied``)."""
        return self._parsed(key, default, _words, "has an empty item")

    def results(self) -> Path:
        """``results=``, the results root the block reads (``results`` by default)."""
        place = self.top / self.text("results", "results")
        if not place.is_dir():
            raise ReproError(f"results={self.text('results')}: {place} is not a directory")
        return place

    def profile(self, key: str = "profile") -> str:
        """A profile's name, or the path of a ``.toml`` file under the top."""
        return profile_source(self.text(key), self.top)

    def done(self) -> None:
        """Refuse a word that no reader asked for."""
        if odd := sorted(set(self._given) - self._read):
            raise ReproError(f"unknown parameter {odd[0]} (it takes "
                             f"{', '.join(sorted(self._read)) or 'none'})")


def profile_source(name: str, top: Path) -> str:
    """A built-in profile's name as it is, a ``.toml`` file's path under ``top``."""
    return str(top / name) if name.endswith(".toml") else name


def configured(source: str, settings: str | None = None) -> Config:
    """The config of a profile, with ``--set``-style overrides (``key=value,...``) if given."""
    from repro.api import configure
    from repro.cli.options import overrides

    changes = overrides(settings) if settings else None
    return configure(source, set=changes)


def _positive_whole(text: str) -> int:
    """``text`` as a whole number of at least 1 (``ValueError`` otherwise)."""
    if not text.isdigit() or int(text) < 1:
        raise ValueError(text)
    return int(text)


def _words(text: str) -> list[str]:
    """``text`` split at commas, no item empty (``ValueError`` otherwise)."""
    words = text.split(",")
    if not all(words):
        raise ValueError(text)
    return words
