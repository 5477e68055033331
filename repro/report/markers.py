"""Generated blocks in a Markdown file: found between their markers, and their bodies replaced.

A block opens with a line ``<!-- report: NAME KEY=VALUE ... -->`` and closes with the line
``<!-- /report -->``; what lies between is its body, which :func:`replace` rewrites (a blank
line on each side of it, so that a table in it is a table). Nothing outside the blocks is
touched, and a file whose blocks are all current comes back byte for byte.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass

from repro.errors import ReproError

OPENING = re.compile(r"^<!-- report: (?P<spec>[^>]*?) -->$")
CLOSING = "<!-- /report -->"


@dataclass(frozen=True)
class Block:
    """One generated block of a file.

    Attributes:
        line: the line number of its opening marker (from 1).
        name: what it is (a key of :data:`repro.report.kinds.KINDS`).
        params: its ``KEY=VALUE`` words, in the order given.
        spec: the marker's words as written (``table1 profile=paper``), to name it.
        body: the text between its markers.
        start, end: the body's span in the file's text.
    """

    line: int
    name: str
    params: dict[str, str]
    spec: str
    body: str
    start: int
    end: int


def _parsed(spec: str, where: str) -> tuple[str, dict[str, str]]:
    """A marker's name and its ``KEY=VALUE`` words."""
    name, *words = spec.split()
    params: dict[str, str] = {}
    for word in words:
        key, equals, value = word.partition("=")
        if not equals or not key or not value:
            raise ReproError(f"{where}: report block {name}: {word!r} is not KEY=VALUE")
        if key in params:
            raise ReproError(f"{where}: report block {name}: {key} is given twice")
        params[key] = value
    return name, params


def blocks(text: str, path: str) -> list[Block]:
    """Every block of ``text`` (the file ``path``, for messages), in order.

    Raises:
        ReproError: a marker without a name, a block left open, nested, or a closing marker
            without its opening one.
    """
    found: list[Block] = []
    opened: tuple[int, str, int] | None = None  # its line, its words, where its body starts
    offset = 0
    for number, line in enumerate(text.splitlines(keepends=True), start=1):
        bare = line.rstrip("\n")
        if (match := OPENING.match(bare)) is not None:
            if opened is not None:
                raise ReproError(f"{path}:{number}: a report block opens inside the one "
                                 f"opened at line {opened[0]}")
            if not match["spec"].split():
                raise ReproError(f"{path}:{number}: a report block without a name")
            opened = (number, match["spec"].strip(), offset + len(line))
        elif bare == CLOSING:
            if opened is None:
                raise ReproError(f"{path}:{number}: {CLOSING} without its opening marker")
            first, spec, start = opened
            name, params = _parsed(spec, f"{path}:{first}")
            found.append(Block(first, name, params, spec, text[start:offset], start, offset))
            opened = None
        offset += len(line)
    if opened is not None:
        raise ReproError(f"{path}:{opened[0]}: a report block is not closed ({CLOSING})")
    return found


def body(generated: str) -> str:
    """What a block holds around ``generated``: a blank line before and after it."""
    return f"\n{generated.strip(chr(10))}\n\n"


def replace(text: str, found: list[Block], bodies: Mapping[int, str]) -> str:
    """``text`` with each block's body (by its opening line) replaced from ``bodies``."""
    parts, last = [], 0
    for block in found:
        if block.line in bodies:
            parts += [text[last:block.start], bodies[block.line]]
            last = block.end
    return "".join([*parts, text[last:]])
