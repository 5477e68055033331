"""The docs' generated blocks, made from the committed summaries (``repro report``).

Every table the README and ``docs/*.md`` quote from ``results/`` lies between markers
(:mod:`repro.report.markers`): ``<!-- report: table1 profile=paper runs=30 -->`` ...
``<!-- /report -->``. :func:`update` remakes each block's body from the summaries (by the
kinds of :data:`repro.report.kinds.KINDS`, over the package's own Table 1 and sweep builders)
and writes the files whose blocks changed, or, checking, writes nothing and says which are
stale. It reads summaries only: no run is made, and the same summaries give the same bytes.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from repro.errors import ReproError
from repro.report import markers
from repro.report.params import Params

PAGES = ("README.md", "docs/*.md")  # where the blocks are, under the repository's top


@dataclass(frozen=True)
class Stale:
    """A block whose body is not what the summaries give.

    Attributes:
        page: the file, as a path under the top.
        line: its opening marker's line.
        spec: the marker's words (``table1 profile=paper runs=30``).
    """

    page: str
    line: int
    spec: str

    def __str__(self) -> str:
        return f"{self.page}:{self.line}: {self.spec} is stale"


def pages(top: Path) -> list[Path]:
    """The Markdown files that may hold blocks, in a fixed order."""
    return [p for pattern in PAGES for p in sorted(top.glob(pattern))]


def generated(block: markers.Block, top: Path, where: str, memo: dict) -> str:
    """A block's body as the summaries give it.

    ``memo`` holds what the report's blocks have read so far (:class:`Params`).

    Raises:
        ReproError: an unknown kind, a bad or unknown parameter, or results that cannot be
            read (none of the profile's, a corrupt one), each said with ``where``.
    """
    from repro.report.kinds import KINDS

    if block.name not in KINDS:
        raise ReproError(f"{where}: unknown report block {block.name!r} (known: "
                         f"{', '.join(KINDS)})")
    params = Params(block.params, top, memo)
    try:
        text = KINDS[block.name](params)
        params.done()
    except (ReproError, ValueError) as err:
        raise ReproError(f"{where}: {block.spec}: {' '.join(str(err).split())}") from None
    return markers.body(text)


def update(top: str | Path = ".", *, check: bool = False) -> list[Stale]:
    """Remake every generated block under ``top``; with ``check``, only say which are stale.

    Args:
        top: the repository's top (its ``README.md``, ``docs/`` and ``results/``).
        check: write nothing.

    Returns:
        The blocks that were stale (and, without ``check``, are now rewritten), in page order.

    Raises:
        ReproError: a malformed marker, an unknown kind, a bad parameter or missing results;
            nothing is written then.
    """
    top = Path(top)
    stale: list[Stale] = []
    rewritten: dict[Path, str] = {}
    memo: dict = {}
    for page in pages(top):
        name = page.relative_to(top).as_posix()
        text = page.read_text()
        found = markers.blocks(text, name)
        changed = {b.line: made for b in found
                   if (made := generated(b, top, f"{name}:{b.line}", memo)) != b.body}
        stale += [Stale(name, b.line, b.spec) for b in found if b.line in changed]
        if changed:
            rewritten[page] = markers.replace(text, found, changed)
    if not check:
        from repro.files import write_atomic_all

        write_atomic_all(rewritten)
    return stale
