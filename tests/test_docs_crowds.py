"""docs/crowds.md's short tables say what the committed sweeps say, cell for cell.

Each of its tables is a sweep's ``sweep.csv`` in a reader's units; a table is found by its
first header cell, and each row it shows is remade here from the csv and compared (the crowd
of one, from the base profile's runs). A table of two conditions names each row's: ``single:
generations per run``. Its commands are ``make crowds``'s, and each command that rebuilds a
table is one of them.
"""

import csv
import re
from pathlib import Path

import pytest
from command_line import exit_code
from testdata import TOP


def _share(x: float) -> str:
    return f"{100 * x:.0f}%"


def _two(x: float) -> str:
    return f"{x:.2f}"


def _bound(x: float) -> str:
    return "0" if x == 0 else "1" if x == 1 else f"{x:.2f}"


def _count(cell: dict) -> str:
    return f"{round(cell['mean'] * cell['runs'])}/{cell['runs']}"


def _wins(cell: dict) -> str:
    return f"{_count(cell)} [{_bound(cell['low'])}, {_bound(cell['high'])}]"


ROWS = {  # a row's label: how its cells are made from the sweep's measures at one value
    "wins (`final_each_generation`) [95% Wilson]": lambda m: _wins(
        m["win_final_each_generation"]),
    "runs with a robot past the line at some step": lambda m: _count(m["win_any_step"]),
    "generations per run": lambda m: f"{m['generations']['mean']:.0f}",
    "answers per run (per user)": lambda m: (f"{m['answers']['mean']:.3g} "
                                             f"({m['answers_per_user']['mean']:.3g})"),
    "share of the run's time spent training": lambda m: _share(m["training_share"]["mean"]),
    "u0 orders pairs as its surrogate (mean over runs)": lambda m: _two(m["agreement"]["mean"]),
    "Spearman(sigma, x at T/2) (mean over runs)": lambda m: _two(m["spearman"]["mean"]),
    "share of generations scored by the collective model": lambda m: _share(
        m["collective_share"]["mean"]),
}

TABLES = {  # a table's first header cell: the sweep it shows, and the condition (or each row's)
    "allied users": ("code_pose/sweep-users", "allied"),
    "users preferring the left, of 4": ("code_pose-crowd4/sweep-opposing_users", "opposing"),
    "mistake teacher, epsilon": ("code_pose/sweep-epsilon", None),
    "lognormal answers of mean 60 s, cv": ("code_pose/sweep-cv", None),
    "cadence (s), `code_pose`: models that learn": ("code_pose", None),
    "cadence (s), `paper`: the paper's models": ("paper", None),
}


def _tables(text: str) -> dict[str, list[list[str]]]:
    """Every markdown table of ``text`` by its first header cell: its rows of cells."""
    found, rows = {}, []
    for line in [*text.splitlines(), ""]:
        if line.startswith("|"):
            rows.append([cell.strip() for cell in line.strip("|").split("|")])
        elif rows:
            found[rows[0][0]] = [rows[0], *rows[2:]]  # without the |---| line
            rows = []
    return found


def _measures(place: Path) -> dict[str, dict[str, dict[str, dict]]]:
    """The csv of the sweep in ``place``: condition -> value -> measure -> {mean, low, high,
    runs}."""
    with open(place / "sweep.csv") as file:
        rows = list(csv.DictReader(file))
    axis = next(iter(rows[0]))
    shown: dict[str, dict[str, dict[str, dict]]] = {}
    for row in rows:
        if not row["mean"]:  # a measure this condition does not have (one user's collective)
            continue
        shown.setdefault(row["condition"], {}).setdefault(row[axis], {})[row["measure"]] = {
            "mean": float(row["mean"]), "low": float(row["low"] or "nan"),
            "high": float(row["high"] or "nan"), "runs": int(row["runs"])}
    return shown


@pytest.mark.parametrize("header", TABLES)
def test_docs_crowds_tables_are_the_committed_sweeps(header):
    sweep, condition = TABLES[header]
    table = _tables((TOP / "docs" / "crowds.md").read_text())[header]
    measures = _measures(TOP / "results" / sweep)
    assert len(table) > 1  # a header and rows
    for label, *cells in table[1:]:
        shown, label = (condition, label) if condition else label.split(": ", 1)
        assert label in ROWS, f"a row this test does not know: {label}"
        values = [v for v in table[0][1:] if v in measures[shown]]  # others: from elsewhere
        assert values == sorted(measures[shown], key=float)  # every point of the sweep
        for value, cell in zip(table[0][1:], cells, strict=True):
            if value in measures[shown]:
                assert cell == ROWS[label](measures[shown][value]), (shown, label, value)


def test_the_crowd_of_one_is_the_base_profiles_single_condition(tmp_path):
    table = _tables((TOP / "docs" / "crowds.md").read_text())["allied users"]
    column = table[0].index("1 (single)")
    two = _measures(TOP / "results" / "code_pose" / "sweep-users")["allied"]["2"]
    runs = two["generations"]["runs"]
    one = tmp_path / "one"  # the base profile's runs as one point of an axis: cv 0 is the base
    assert exit_code(["sweep", "cv", "--values", "0", "--conditions", "single", "--runs",
                      str(runs), "--profile", "code_pose", "--results", str(TOP / "results"),
                      "--root", str(tmp_path / "runs"), "--saved-only", "--out", str(one)]) == 0
    measures = _measures(one)["single"]["0"]
    shown = [(row[0], row[column]) for row in table[1:] if row[column] != "-"]
    assert len(shown) >= 3  # wins, the line, generations
    for label, cell in shown:
        assert cell == ROWS[label](measures), label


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
