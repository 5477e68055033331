"""The commits that changed what a run computes: a result made before one may not remake.

A run is a pure function of (config, seed) only for one version of the code: a commit that
changes the bytes of a run made from the same config (a fix in the physics, a new order of
the server's steps) makes every result saved before it a result of older code. Each such
commit is declared here, once, in :data:`CHANGES`; a commit that changes a profile's config
needs no entry (its runs have another config sha256, and a table refuses the mix).

A result *predates* a change when the change is not an ancestor of (or) the commit that made
it (``git merge-base --is-ancestor``). Only a git checkout holding both commits can say so:
:func:`lacked` asks the package's own repository, and else the recorded package version (a
release at or after every change's ``version`` holds it). The committed results carry the
answer with them, in their manifest (:mod:`repro.manifest`), so loading them needs no git.
"""

from __future__ import annotations

import functools
import re
import subprocess
from dataclasses import dataclass
from pathlib import Path

_HEX = re.compile(r"[0-9a-f]{7,40}")


@dataclass(frozen=True)
class Change:
    """A commit after which the same config and seed give another run than before it.

    Attributes:
        commit: its full hash.
        version: the first release of the package that holds it (``pyproject.toml``).
        what: what it changed, in a few words.
    """

    commit: str
    version: str
    what: str

    @property
    def short(self) -> str:
        """Its hash as git abbreviates it in a log (7 digits)."""
        return self.commit[:7]


CHANGES = (
    Change("b25c4324ebd4c6cee165abd8ea995f5464768e14", "0.2.0",
           "every ranking uses the sigma of the population it ranks"),
    Change("c6ae35833cad9b52732b5d1e3f3e9566dd2bb1a5", "0.2.0",
           "every evaluation starts from a reset world"),
)


def by_short(text: str) -> Change:
    """The declared change a hash (full or abbreviated) names.

    Raises:
        KeyError: no declared change has that hash.
    """
    found = [c for c in CHANGES if _HEX.fullmatch(text) and c.commit.startswith(text)]
    if len(found) != 1:
        raise KeyError(text)
    return found[0]


@functools.cache
def _is_ancestor(change: str, commit: str) -> bool | None:
    """Whether ``change`` is ``commit`` or one of its ancestors; None if git cannot tell."""
    try:
        out = subprocess.run(["git", "merge-base", "--is-ancestor", change, commit],
                             cwd=Path(__file__).parent, capture_output=True, timeout=30,
                             check=False)
    except (OSError, subprocess.SubprocessError):
        return None
    return {0: True, 1: False}.get(out.returncode)  # 128: a commit unknown here, or no git


def lacked_by_history(commit: str) -> tuple[Change, ...] | None:
    """The declared changes ``commit`` does not hold, by this checkout's git history.

    Returns:
        Those changes (empty: it holds every one), or None when git cannot tell (no
        repository, or one without that commit, e.g. a shallow clone, or no hash at all).
    """
    if not _HEX.fullmatch(commit):
        return None
    held = [_is_ancestor(change.commit, commit) for change in CHANGES]
    if None in held:
        return None
    return tuple(c for c, has in zip(CHANGES, held, strict=True) if not has)


def release(versions: str) -> tuple[int, ...] | None:
    """The package's release in a recorded ``versions`` string (``repro=0.2.0,...``)."""
    for item in versions.split(","):
        name, _, version = item.partition("=")
        if name == "repro" and re.fullmatch(r"\d+(\.\d+)*", version):
            return tuple(int(part) for part in version.split("."))
    return None


def lacked(commit: str, versions: str) -> tuple[Change, ...] | None:
    """The declared changes a run made at ``commit`` does not hold, or None if unknown.

    The git history decides where it knows the commit; else a recorded release at or after
    every change's holds them all. A release before a change's says nothing: its last
    commits may hold the change already.
    """
    found = lacked_by_history(commit)
    if found is not None:
        return found
    made = release(versions)
    if made is not None and all(made >= release(f"repro={c.version}") for c in CHANGES):
        return ()
    return None
