"""``repro report``: the docs' generated blocks are what the committed summaries give.

The first test is the one that keeps every number in the README and docs/*.md honest: each
block between ``<!-- report: ... -->`` markers must be byte for byte what ``repro report``
makes from ``results/`` (Table 1, the sweeps, the crowd studies, the audit).
"""

import os

import pytest
from command_line import exit_code, refused
from testdata import TOP

from repro import report


def test_every_generated_block_of_the_docs_is_what_the_committed_summaries_give(capsys):
    status = exit_code(["report", "--check", "--top", str(TOP)])
    assert status == 0, capsys.readouterr()  # a stale block, or one that cannot be made
    pages = {page.relative_to(TOP).as_posix() for page in report.pages(TOP)
             if "<!-- report: " in page.read_text()}
    assert {"README.md", "docs/results.md", "docs/cadence.md", "docs/crowds.md",
            "docs/fidelity.md", "docs/learning.md"} <= pages


def _top(tmp_path, block: str):
    """A repository top with one page holding ``block``, reading the committed results."""
    top = tmp_path / "top"
    (top / "docs").mkdir(parents=True)
    os.symlink(TOP / "results", top / "results")
    (top / "README.md").write_text(f"# Title\n\n{block}\n<!-- /report -->\n\nThe end.\n")
    return top


def test_a_stale_block_is_named_by_check_and_rewritten_as_table1_writes_it(tmp_path, capsys):
    top = _top(tmp_path, "<!-- report: table1 profile=paper runs=3 -->\n\n| 1 | 2 |\n")
    before = (top / "README.md").read_bytes()
    assert exit_code(["report", "--check", "--top", str(top)]) == 1
    out = capsys.readouterr().out.splitlines()
    assert out[0] == "README.md:3: table1 profile=paper runs=3 is stale"
    assert (top / "README.md").read_bytes() == before  # --check writes nothing

    assert exit_code(["report", "--top", str(top)]) == 0
    assert exit_code(["table1", "--runs", "3", "--results", str(TOP / "results"), "--root",
                      str(tmp_path / "runs"), "--out", str(tmp_path / "t1")]) == 0
    title, _, table = (tmp_path / "t1" / "table1.md").read_text().partition("\n")
    assert title.startswith("# Table 1")
    written = (top / "README.md").read_text()
    assert written == (f"# Title\n\n<!-- report: table1 profile=paper runs=3 -->\n\n"
                       f"{table.strip()}\n\n<!-- /report -->\n\nThe end.\n")
    capsys.readouterr()
    assert exit_code(["report", "--check", "--top", str(top)]) == 0  # current: no change
    assert (top / "README.md").read_text() == written


@pytest.mark.parametrize(("block", "named"), [
    ("<!-- report: nosuch profile=paper -->", ("README.md:3", "nosuch")),
    ("<!-- report: table1 profile=paper runs=3 colour=red -->", ("README.md:3", "colour")),
    ("<!-- report: table1 profile=paper runs=none -->", ("README.md:3", "runs=none")),
    ("<!-- report: table1 profile=paper runs=3 cadence=fast -->", ("README.md:3", "cadence=fast")),
    ("<!-- report: table1 profile=nosuch_profile -->", ("README.md:3", "nosuch_profile")),
    ("<!-- report: table1 profile=paper results=docs -->", ("README.md:3", "no complete runs")),
    ("<!-- report: file path=README.md -->", ("README.md:3", "path=README.md")),
    ("<!-- report: crowd axis=users profile=code_pose values=2 rows=wins,colour -->",
     ("README.md:3", "colour")),
])
def test_bad_input_is_one_line_and_exit_status_2(tmp_path, capsys, block, named):
    top = _top(tmp_path, block)
    before = (top / "README.md").read_bytes()
    assert exit_code(["report", "--top", str(top)]) == 2
    refused(capsys, *named)
    assert (top / "README.md").read_bytes() == before


def test_a_top_without_a_readme_is_refused(tmp_path, capsys):
    assert exit_code(["report", "--check", "--top", str(tmp_path)]) == 2
    refused(capsys, str(tmp_path), "README.md")


def test_help_says_what_it_does(capsys):
    assert exit_code(["report", "--help"]) == 0
    text = " ".join(capsys.readouterr().out.split())
    for said in ("results/", "--check", "exits 1", "<!-- report:", "exit status 2"):
        assert said in text, said


def _body(top) -> list[list[str]]:
    """The cells of the one generated table of ``top``'s README, its header first."""
    rows = [line for line in (top / "README.md").read_text().splitlines()
            if line.startswith("|") and not line.startswith("|---")]
    return [[cell.strip() for cell in row.strip("|").split("|")] for row in rows]


def _saved(profile: str, runs: int):
    """The committed runs of ``profile`` at 60 s, seeds below ``runs``, as load_results has them."""
    import repro

    frame = repro.load_results(TOP / "results" / profile)
    return frame[(frame.cadence_s == 60) & (frame["index"] < runs)]


def test_conditions_cells_are_the_runs_counted_from_their_summaries(tmp_path):
    block = ("<!-- report: conditions runs=10 columns=published:wins,code:wins,code:any_step,"
             "code:generations,code:agreement,code:collective,code:answers -->")
    top = _top(tmp_path, block)
    assert exit_code(["report", "--top", str(top)]) == 0
    head, *rows = _body(top)
    assert head[1:3] == ["the paper: wins/runs", "`code`: wins/runs"]
    assert "median over runs" in head[5]
    saved = _saved("code", 10)  # at 10 runs the pooled share and the mean differ
    for condition, published, wins, any_step, generations, agreement, share, answers in rows:
        mine = saved[saved.condition == condition]
        assert published.endswith("/300")
        assert wins == f"{mine.success.sum()}/{len(mine)}"
        assert any_step == f"{mine.success_any_step.sum()}/{len(mine)}"
        g = mine.generations
        assert generations == f"{g.mean():.3g} ± {g.std(ddof=1):.3g}"
        assert agreement == f"{mine.agree_u0_median.median():.2f}"
        pooled = mine.generations_collective.sum() / g.sum()  # Table 1's, not a mean over runs
        assert share == ("-" if condition == "single" else f"{pooled:.0%}")
        assert answers == f"{mine.preferences.mean():.3g}"


def test_crowd_and_chain_wins_are_the_runs_counted_from_their_summaries(tmp_path):
    top = _top(tmp_path, "<!-- report: crowd axis=users profile=code_pose values=2,4 runs=3 "
                         "conditions=allied rows=wins,generations -->")
    assert exit_code(["report", "--top", str(top)]) == 0
    head, wins, generations = _body(top)
    assert head[1:] == ["2", "4"] and "mean over runs" in generations[0]
    for cell, mean, profile in zip(wins[1:], generations[1:], ["code_pose", "code_pose-users-4"],
                                   strict=True):
        mine = _saved(profile, 3)
        mine = mine[mine.condition == "allied"]
        assert cell.startswith(f"{mine.success.sum()}/3 [")
        assert mean == f"{mine.generations.mean():.0f}"

    top = _top(tmp_path / "chain", "<!-- report: chain runs=3 columns=published,code_pose -->")
    assert exit_code(["report", "--top", str(top)]) == 0
    head, *rows = _body(top)
    assert head[1:] == ["the paper (300)", "`code_pose` (3)"]
    mine = _saved("code_pose", 3)
    for condition, row in zip(("single", "allied", "opposing"), rows, strict=False):
        assert row[0] == f"{condition} wins (rate)"
        assert row[2].startswith(f"{mine[mine.condition == condition].success.sum()} (")
