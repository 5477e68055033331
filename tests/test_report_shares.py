"""The collective_grid block: each candidate's share is Table 1's, and the rule's test applied."""

from pathlib import Path

import pytest

import repro
from repro.errors import ReproError
from repro.report.params import Params
from repro.report.shares import collective_grid

TOP = Path(__file__).resolve().parents[1]
CANDIDATES = {"code_289e371": {},
              "code_289e371-h5": {"models.hidden": 5, "name": "code_289e371-h5"}}


def rows(**given):
    text = collective_grid(Params(given, TOP))
    return [[cell.strip() for cell in line.strip("|").split("|")] for line in text.splitlines()[2:]]


def test_each_candidates_pooled_share_is_its_table1s_and_the_test_follows_the_rule():
    made = rows(candidates=",".join(CANDIDATES), window="1")
    for changes, row in zip(CANDIDATES.values(), made, strict=True):
        table = repro.table1("code_289e371", runs=3, set=changes or None,
                             conditions=["allied", "opposing"])
        share = {c: table[(table.quantity == "collective_share") & (table.condition == c)]
                 .ours.item() for c in ("allied", "opposing")}
        assert row[0] == str(changes.get("models.hidden", 4)) and row[1] == "code 1000"
        assert float(row[2].split()[0]) == pytest.approx(share["allied"], abs=5e-4)
        assert float(row[3].split()[0]) == pytest.approx(share["opposing"], abs=5e-4)
        deviation = max(abs(share["allied"] - 0.69), abs(share["opposing"] - 0.53))
        assert float(row[5]) == pytest.approx(deviation, abs=5e-4)
        assert row[6] == ("yes" if share["allied"] > share["opposing"] else "no")  # window 1
        assert len(row[2].split("/")) == 3  # one share per run
        generations = [table[(table.quantity == "generations_mean") & (table.condition == c)]
                       .ours.item() for c in ("allied", "opposing")]
        assert row[7] == " / ".join(f"{g:.0f}" for g in generations)


def test_a_missing_candidate_or_too_few_runs_is_one_error_naming_it():
    with pytest.raises(ReproError, match="code_289e371-h99"):
        rows(candidates="code_289e371-h99")
    with pytest.raises(ReproError, match="code_289e371-h5 has 3 allied runs, not 4"):
        rows(candidates="code_289e371-h5", runs="4")
