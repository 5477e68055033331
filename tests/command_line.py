"""The ``repro`` command line, run in-process for the tests."""

from repro.cli import main


def exit_code(argv: list[str]) -> int:
    """Run ``repro argv`` and return its exit status (argparse's own errors included)."""
    try:
        return main(argv)
    except SystemExit as stop:
        return stop.code
