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
    assert exit_code(["report", "--check", "--top", str(TOP)]) == 0, capsys.readouterr().out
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
    ("<!-- report: table1 profile=nosuch_profile -->", ("README.md:3", "nosuch_profile")),
    ("<!-- report: table1 profile=paper results=docs -->", ("README.md:3", "no complete runs")),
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
