"""Where the commands write: each place checked before any work, nothing half-made left.

A place that cannot be written is refused in one line before the first run; a directory made
for a command that then fails is removed again if it holds no run.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path

from repro.cli.options import UsageError
from repro.names import table_file


def writable(path: Path, what: str) -> None:
    """Raise UsageError unless ``path`` is, or can be made, a directory we can write in.

    Nothing is left behind: the check makes and removes a hidden directory in the nearest
    place that exists.
    """
    existing = Path(path)
    while not os.path.lexists(existing) and existing.parent != existing:
        existing = existing.parent
    if not existing.is_dir():
        raise UsageError(f"{what} {path} cannot be made: {existing} is not a directory")
    if run := _run_around(existing):
        raise UsageError(f"{what} {path} is inside the run directory {run}, which holds only "
                         f"what its run writes")
    try:
        os.rmdir(tempfile.mkdtemp(prefix=".repro-check-", dir=existing))
    except OSError as err:
        raise UsageError(f"{what} {path} cannot be written: "
                         f"{err.strerror or err} ({existing})") from None


def _run_around(place: Path) -> Path | None:
    """The run directory ``place`` is or is in (one holding a run's summary), if any."""
    return next((d for d in (place, *place.absolute().parents)
                 if table_file(d, "summary").is_file()), None)


@contextlib.contextmanager
def no_empty_leftovers(directory: Path) -> Iterator[None]:
    """On failure or a stop, remove the empty directories made under ``directory``.

    It and its parents go too if made now and empty: a stopped batch leaves its complete runs.
    """
    chain = [d for d in (directory, *directory.parents) if not os.path.lexists(d)]
    before = set(_directories(directory))
    try:
        yield
    except BaseException:
        made = [d for d in _directories(directory) if d not in before]
        for empty in [*sorted(made, key=lambda d: -len(d.parts)), *chain]:  # deepest first
            with contextlib.suppress(OSError):  # one that holds something stays
                os.rmdir(empty)
        raise


def _directories(place: Path) -> list[Path]:
    """``place`` and every directory under it (none if it does not exist)."""
    return [Path(d) for d, _, _ in os.walk(place)]


def figure_out(path: Path, *, force: bool) -> Path:
    """Return a figure's path once it is known to be writable and not in the way."""
    if path.suffix.lower() != ".png":
        raise UsageError(f"{path}: figures are PNG files, name it *.png")
    return file_out(path, force=force)


def file_out(path: Path, *, force: bool) -> Path:
    """Return an output file's path once its place is writable and nothing is in the way."""
    if path.is_dir():
        raise UsageError(f"{path} is a directory, not a file")
    if path.exists() and not force:
        raise UsageError(f"{path} exists already (use --force to replace it)")
    if not path.parent.is_dir():
        raise UsageError(f"{path} cannot be written: {path.parent} "
                         f"{'is not a directory' if path.parent.exists() else 'does not exist'}")
    writable(path.parent, f"{path}: its directory")
    return path


def replaceable(directory: Path, names: tuple[str, ...], what: str) -> None:
    """Refuse, before any run, a file of ``names`` in ``directory`` that is not a file."""
    for name in names:
        if os.path.lexists(directory / name) and not (directory / name).is_file():
            raise UsageError(f"{directory / name} is not a file, so {what} cannot be written "
                             f"there: move it away")


@contextlib.contextmanager
def writing(path: Path) -> Iterator[None]:
    """Turn a failed write of ``path`` into one line."""
    try:
        yield
    except OSError as err:
        raise UsageError(f"cannot write {err.filename or path}: {err.strerror or err}") from None
