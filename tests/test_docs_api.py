"""docs/api.md: its data dictionary lists every column the code writes, and its example runs."""

import csv
import re

import pytest
from testdata import TOP

from repro import catalog, summary
from repro.experiment import SCHEMAS
from repro.stats import measures, sweep, table1

API = TOP / "docs" / "api.md"


def _section(title: str) -> str:
    """The text of the ``### title`` section of docs/api.md."""
    text = API.read_text()
    start = text.index(f"\n### {title}\n")
    end = text.find("\n### ", start + 1)
    return text[start:end if end >= 0 else None]


def _names(text: str) -> list[str]:
    """The names in the first cell of each table row: ``| `name` | ...``."""
    return re.findall(r"^\| `([a-z0-9_]+)`", text, flags=re.MULTILINE)


def _table_rows(text: str, header: str) -> list[str]:
    """The first-column names of the table whose header row starts ``| header |``."""
    start = text.index(f"| {header} |")
    block = text[start:].split("\n\n")[0]
    return _names(block)


@pytest.mark.parametrize("name", ["generations", "preferences", "models", "endings"])
def test_each_log_s_columns_are_the_docs_columns(name):
    assert _names(_section(f"{name}.parquet")) == SCHEMAS[name].names


def test_a_live_run_s_answers_columns_are_the_docs_columns():
    from repro.live.answers import ANSWERS_SCHEMA

    assert _names(_section("answers.parquet")) == ANSWERS_SCHEMA.names


def test_the_summary_s_columns_are_the_docs_columns():
    assert _names(_section("summary.parquet and the result files")) == summary.SCHEMA.names


def test_load_results_columns_are_the_summary_s_then_the_docs_columns():
    shown = _names(_section("load_results"))
    after = [c for c in catalog.columns() if c not in summary.SCHEMA.names]
    assert shown == after


def test_table1_csv_columns_and_quantities_are_the_docs_ones():
    text = _section("table1.csv")
    assert _table_rows(text, "column") == list(table1.CSV_COLUMNS)
    with open(TOP / "results" / "paper" / "cadence=60" / "table1.csv") as file:
        quantities = list(dict.fromkeys(row["quantity"] for row in csv.DictReader(file)))
    assert _table_rows(text, "quantity") == quantities


def test_sweep_csv_columns_measures_and_trend_columns_are_the_docs_ones():
    text = _section("sweep.csv and trend.csv")
    columns = re.findall(r"^\| `([a-z0-9_]+)`(?: or [^|]*)? \|", text.split("| measure |")[0],
                         flags=re.MULTILINE)
    assert columns == ["cadence_s", *sweep.COLUMNS]
    assert _table_rows(text, "measure | one number per run") == [m.name for m in
                                                                 measures.MEASURES]
    trend = text[text.index("`trend.csv` (and"):]
    assert _names(trend) == [c for c in sweep.TREND_COLUMNS]


def test_the_worked_example_runs_as_it_stands(monkeypatch, capsys):
    import matplotlib

    matplotlib.use("Agg")
    blocks = re.findall(r"```python\n(.*?)```", API.read_text(), flags=re.DOTALL)
    assert len(blocks) == 1
    monkeypatch.chdir(TOP)
    scope: dict = {}
    exec(compile(blocks[0], str(API), "exec"), scope)  # noqa: S102
    import matplotlib.pyplot as plt

    plt.close("all")
    out = capsys.readouterr().out
    assert "generations," in out and "u0_agreement_mean" in out
    assert scope["one"].summary["generations"] == len(scope["g"])
    assert len(scope["wins"]) == 4 and set(scope["wins"]["n"]) == {10}
    assert {"results", "results/libm"} <= set(scope["runs"]["root"])
