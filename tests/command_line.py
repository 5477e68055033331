"""The ``repro`` command line, run in-process for the tests, and what its refusals must say.

A refusal is checked by its stable parts (issue 33): one line on stderr that starts with
``repro: error`` (``repro COMMAND: error`` when argparse refuses an argument) and names what was
wrong, the value the user gave and the setting it was given to, never by its English wording,
so that a message can be reworded without editing the tests.
"""

import re

from repro.cli import main

REFUSAL = re.compile(r"repro(?: [a-z0-9_-]+)*: error: ")  # argparse's: "repro table1: error: "


def exit_code(argv: list[str]) -> int:
    """Run ``repro argv`` and return its exit status (argparse's own errors included)."""
    try:
        return main(argv)
    except SystemExit as stop:
        return stop.code


def refused(capsys, *parts: object, progress: bool = False) -> str:
    """The one line of stderr that refused the input; it names each of ``parts``.

    Fails on no line or more than one (a traceback, a note before the error), on a line that
    is not ``repro``'s error, and on a line that does not name every part. ``progress``: a
    batch that started may say how it went first; its refusal is then the last line.
    """
    return refusal(capsys.readouterr().err, *parts, progress=progress)


def refusal(err: str, *parts: object, progress: bool = False) -> str:
    """:func:`refused`, of the stderr a ``repro`` subprocess left (``err``)."""
    lines = err.strip().splitlines()
    assert lines and (progress or len(lines) == 1), lines
    line = lines[-1]
    assert REFUSAL.match(line), lines
    for part in parts:
        assert str(part) in line, (str(part), line)
    return line


def naming(*parts: object) -> str:
    """A ``pytest.raises(match=...)`` pattern: the message names every one of ``parts``."""
    return "(?s)" + "".join(f"(?=.*{re.escape(str(part))})" for part in parts)
