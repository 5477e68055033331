"""A block's ``KEY=VALUE`` words, read by type; a word no reader asked for is refused."""

from __future__ import annotations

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

    def whole(self, key: str, default: object = _REQUIRED) -> int:
        """``key`` as a positive whole number."""
        value = self.text(key, default)
        if not isinstance(value, str):
            return value  # type: ignore[return-value]
        if not value.isdigit() or int(value) < 1:
            raise ReproError(f"{key}={value} is not a positive whole number")
        return int(value)

    def number(self, key: str, default: object = _REQUIRED) -> float | None:
        """``key`` as a number (``60``, ``7.5``)."""
        value = self.text(key, default)
        if not isinstance(value, str):
            return value  # type: ignore[return-value]
        try:
            return float(value)
        except ValueError:
            raise ReproError(f"{key}={value} is not a number") from None

    def numbers(self, key: str, default: object = _REQUIRED) -> list[float] | None:
        """``key`` as comma-separated numbers (``15,30,60``)."""
        value = self.text(key, default)
        if not isinstance(value, str):
            return value  # type: ignore[return-value]
        try:
            return [float(v) for v in value.split(",")]
        except ValueError:
            raise ReproError(f"{key}={value} is not comma-separated numbers") from None

    def names(self, key: str, default: object = _REQUIRED) -> list[str] | None:
        """``key`` as comma-separated words (``single,allied``)."""
        value = self.text(key, default)
        if not isinstance(value, str):
            return value  # type: ignore[return-value]
        names = value.split(",")
        if not all(names):
            raise ReproError(f"{key}={value} has an empty item")
        return names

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
