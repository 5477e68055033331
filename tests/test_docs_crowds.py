"""docs/crowds.md's commands are ``make crowds``'s, and each command that rebuilds a table is one.

Its tables are generated blocks (``repro report``): ``tests/cli/test_report.py`` holds them to
the committed sweeps.
"""

import re

from testdata import TOP


def _make_defaults(makefile: str) -> dict[str, str]:
    """The Makefile's ``NAME ?= value`` defaults."""
    return dict(re.findall(r"^(\w+) *\?= *(.*?) *$", makefile, flags=re.M))


def _studies_block(text: str) -> list[str]:
    """The commands of crowds.md's "The studies" code block."""
    section = text.split("## The studies\n", 1)[1]
    return section.split("```\n", 2)[1].splitlines()


def test_make_crowds_runs_the_studies_crowds_md_lists():
    makefile = (TOP / "Makefile").read_text()
    defaults = _make_defaults(makefile)
    recipe = makefile.split("\ncrowds:", 1)[1].split("\n\n", 1)[0].splitlines()[1:]
    made = [re.sub(r"\$\((\w+)\)", lambda m: defaults[m[1]],
                   line.strip().replace("$(BIN)/", "").replace(" --workers $(WORKERS)", "")
                   .replace(" $(BATCH)", ""))
            for line in recipe]
    assert made == _studies_block((TOP / "docs" / "crowds.md").read_text())


def test_each_saved_only_command_of_crowds_md_is_a_study_it_lists():
    text = (TOP / "docs" / "crowds.md").read_text()
    studies = _studies_block(text)
    rebuilt = [line for line in text.splitlines()
               if line.startswith("repro sweep") and line.endswith(" --saved-only")]
    assert len(rebuilt) == 5  # crowd size, mixes, noise, timing, cadence
    for line in rebuilt:
        assert line.removesuffix(" --saved-only") in studies, line
