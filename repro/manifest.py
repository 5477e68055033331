"""A results root's manifest: each result's commit, the changes it predates, its audit.

``<results>/manifest.csv`` (:func:`repro.layout.manifest_file`) lists every result under its
root, a row each: the result's place under the root, the commit recorded in it, the declared
results-changing commits (:data:`repro.changes.CHANGES`) that commit does not hold, and what
making it again gave (``repro audit --record``): nothing until it is remade, then
``identical`` or ``differs: ...`` with the commit that remade it. Its first line names the
declared changes it was made for.

``repro manifest`` makes it from the git history (:func:`build`) and it is committed, so that
:func:`check`, which loading a table's results calls on each (:mod:`repro.results_tree`), needs no
git: a result that predates a declared change is read only if its manifest lists it at that
commit (it is marked, for the audit to clear); a result it does not list (a later one, or one
replaced) is judged by the history or its release (:func:`repro.changes.lacked`).
"""

from __future__ import annotations

import csv
import functools
import io
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, replace
from pathlib import Path

from repro import changes, layout
from repro.errors import StoreError
from repro.files import write_atomic

FIELDS = ("result", "git_commit", "predates", "audit", "audited_at")
_DECLARED = "# results-changing commits: "


@dataclass(frozen=True)
class Entry:
    """One result's row of its root's manifest.

    Attributes:
        result: its place under the results root (``paper/cadence=60/single/seed=0000.parquet``).
        git_commit: the commit its provenance records.
        predates: the declared changes that commit does not hold (their short hashes).
        audit: what making it again gave: ``""`` (not remade), ``identical`` or
            ``differs: <what>``.
        audited_at: the commit of the code that remade it (``""`` if not remade).
    """

    result: str
    git_commit: str
    predates: tuple[str, ...] = ()
    audit: str = ""
    audited_at: str = ""


def declared() -> str:
    """The manifest's first line: the declared changes it is made for."""
    return _DECLARED + " ".join(c.short for c in changes.CHANGES)


def read(results: str | Path) -> dict[str, Entry]:
    """A results root's manifest, by result; empty if it has none.

    Raises:
        StoreError: it is unreadable, malformed, or made for other declared changes.
    """
    file = layout.manifest_file(results)
    try:
        stat = file.stat()
    except FileNotFoundError:
        return {}
    except OSError as err:
        raise StoreError(f"{file}: {err.strerror or err}") from None
    return _read(str(file), stat.st_mtime_ns, stat.st_size)


@functools.lru_cache(maxsize=8)
def _read(file: str, _mtime_ns: int, _size: int) -> dict[str, Entry]:
    """The entries of a manifest file (cached while it is the same file)."""
    try:
        text = Path(file).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as err:
        raise StoreError(f"{file} is not readable: {err}") from None
    first, _, rest = text.partition("\n")
    if first != declared():
        raise StoreError(f"{file} was made for other results-changing commits ({first!r}, not "
                         f"{declared()!r}): make it again with repro manifest")
    rows = csv.DictReader(io.StringIO(rest))
    if tuple(rows.fieldnames or ()) != FIELDS:
        raise StoreError(f"{file} is not a manifest (columns {', '.join(FIELDS)})")
    entries = {}
    for row in rows:
        if None in row or any(row[f] is None for f in FIELDS):
            raise StoreError(f"{file}, line {rows.line_num + 1}: not {len(FIELDS)} fields")
        entries[row["result"]] = Entry(row["result"], row["git_commit"],
                                       tuple(row["predates"].split()), row["audit"],
                                       row["audited_at"])
    return entries


def write(results: str | Path, entries: Iterable[Entry]) -> Path:
    """Write a results root's manifest whole, its rows in the order of their places."""
    out = io.StringIO()
    out.write(declared() + "\n")
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(FIELDS)
    for entry in sorted(entries, key=lambda e: e.result):
        writer.writerow([entry.result, entry.git_commit, " ".join(entry.predates),
                         entry.audit, entry.audited_at])
    file = layout.manifest_file(results)
    write_atomic(file, out.getvalue())
    return file


def place_in(file: Path) -> tuple[Path, str]:
    """A result's results root and its place under it, as the manifest names it."""
    root = layout.results_root(file)
    return root, file.relative_to(root).as_posix()


def build(top: str | Path) -> dict[Path, list[Entry]]:
    """Every results root under ``top``, with its manifest made from the git history.

    What an audit recorded for a result is kept while the result's commit is the same.

    Raises:
        StoreError: a result is unreadable or foreign, or the history here cannot tell
            which declared changes its commit holds (no git, or a shallow clone).
    """
    from repro.results_tree import read_result  # it checks each result with this module

    made: dict[Path, list[Entry]] = {}
    for file in layout.every_result_file(top):
        _, provenance = read_result(file)
        root, place = place_in(file)
        commit = provenance.get("git_commit", "")
        lacking = changes.lacked_by_history(commit)
        if lacking is None:
            raise StoreError(f"{file}: this checkout's git history cannot tell which declared "
                             f"results-changing commits its commit {commit[:12]!r} holds (run "
                             f"repro manifest in a full clone)")
        entry = Entry(place, commit, tuple(c.short for c in lacking))
        kept = read(root).get(place)
        if kept is not None and kept.git_commit == commit:
            entry = replace(entry, audit=kept.audit, audited_at=kept.audited_at)
        made.setdefault(root, []).append(entry)
    return made


def record(results: str | Path, found: Mapping[str, Entry]) -> Path:
    """Write what an audit found (entries by place) into a results root's manifest."""
    return write(results, {**read(results), **found}.values())


def check(file: Path, provenance: Mapping[str, str]) -> None:
    """Refuse a result made before a declared change, unless its manifest marks it.

    Raises:
        StoreError: it predates a declared change and its manifest does not list it at its
            commit, or it records a release before a change and neither the manifest nor
            the history here can tell whether its commit holds that change.
    """
    root, place = place_in(file)
    commit = provenance.get("git_commit", "")
    listed = read(root).get(place)
    if listed is not None and listed.git_commit == commit:
        return  # its manifest says what it predates: it is marked
    versions = provenance.get("versions", "")
    lacking = changes.lacked(commit, versions)
    manifest = layout.manifest_file(root)
    if lacking:
        change = lacking[-1]
        raise StoreError(f"{file} was made at commit {commit[:10]}, before the "
                         f"results-changing commit {change.short} ({change.what}), and "
                         f"{manifest} does not mark it: list it (repro manifest), or replace it "
                         f"with its run made now")
    if lacking is None and changes.release(versions) is not None:
        raise StoreError(f"{file} was made at commit {commit[:10]} by repro "
                         f"{'.'.join(map(str, changes.release(versions)))}, and neither "
                         f"{manifest} nor the git history here tells whether that commit holds "
                         f"the results-changing commits "
                         f"{', '.join(c.short for c in changes.CHANGES)}: list it with repro "
                         f"manifest in a full clone")
