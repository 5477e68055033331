"""Batches that cannot start by accident: --dry-run, a --results that must exist, where it wrote."""

import pytest
from command_line import exit_code, refused
from testdata import QUICK, TOP

SHORT = ["--profile", str(QUICK), "--set", "run.duration_s=20,name=quick20"]  # seconds a run


def _tree(place):
    """Every path under ``place`` with its bytes (files) or None (directories)."""
    return {p: p.read_bytes() if p.is_file() else None for p in sorted(place.rglob("*"))}


@pytest.mark.parametrize("command", [["table1"], ["sweep", "cadence", "--values", "10"]])
def test_a_results_directory_that_does_not_exist_is_refused_and_nothing_made(command, tmp_path,
                                                                              capsys):
    typo = tmp_path / "result"
    assert exit_code([*command, *SHORT, "--runs", "1", "--conditions", "single", "--results",
                      str(typo), "--root", str(tmp_path / "runs")]) == 2
    refused(capsys, f"--results {typo}", "--new-results")
    assert not any(tmp_path.iterdir())


def test_new_results_needs_results_and_dry_run_needs_runs_to_make(tmp_path, capsys):
    assert exit_code(["table1", *SHORT, "--new-results", "--root", str(tmp_path)]) == 2
    refused(capsys, "--new-results", "--results")
    assert exit_code(["table1", *SHORT, "--dry-run", "--saved-only", "--results",
                      str(TOP / "results"), "--root", str(tmp_path)]) == 2
    refused(capsys, "--saved-only", "--dry-run")


def test_a_dry_run_says_what_it_would_make_and_where_and_makes_nothing(tmp_path, capsys):
    results, root = tmp_path / "results", tmp_path / "runs"
    argv = ["table1", *SHORT, "--conditions", "single", "--results", str(results),
            "--new-results", "--root", str(root), "--workers", "1"]
    assert exit_code([*argv, "--runs", "2", "--dry-run"]) == 0
    out = capsys.readouterr().out
    assert not results.exists() and not root.exists()
    lines = out.splitlines()
    assert lines[0].startswith("dry run, nothing made: 2 runs planned (single, 2 a condition)")
    assert lines[1] == (f"would make 2 runs under {root / 'quick20' / 'cadence=10'}, saving "
                        f"their summaries in {results}")
    assert lines[2].startswith("2 runs to do at ~") and "on 1 worker slots" in lines[2]
    assert lines[3] == (f"would write table1.md, table1.csv, table1.png in "
                        f"{results / 'quick20' / 'cadence=10'}")
    assert exit_code([*argv, "--runs", "1"]) == 0  # one run made and saved
    err = capsys.readouterr().err
    assert f"wrote table1.md, table1.csv, table1.png in {results / 'quick20' / 'cadence=10'}" \
        in err
    before = _tree(tmp_path)
    assert exit_code([*argv, "--runs", "2", "--dry-run"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].endswith(f"; 1 saved in {results}")
    assert lines[2].startswith("1 runs to do at ~") and "from 1 done" in lines[2]
    assert _tree(tmp_path) == before


def test_a_dry_run_of_a_committed_sweep_makes_nothing_and_a_sweep_says_where_it_wrote(
        tmp_path, capsys):
    results = TOP / "results"
    argv = ["sweep", "epsilon", "--values", "0,0.1,0.2,0.3", "--conditions", "single,allied",
            "--runs", "10", "--profile", "code_pose", "--results", str(results), "--root",
            str(tmp_path / "runs")]
    committed = _tree(results / "code_pose" / "sweep-epsilon")
    assert exit_code([*argv, "--dry-run"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == (f"dry run, nothing made: 80 runs planned (single, allied, 10 a "
                        f"condition, at 4 points: epsilon = 0, epsilon = 0.1, epsilon = 0.2, "
                        f"epsilon = 0.3); 80 saved in {results}")
    assert lines[1:] == ["would make no run: every one is saved or complete",
                         f"would write sweep.md, sweep.csv, trend.csv, sweep.png in "
                         f"{results / 'code_pose' / 'sweep-epsilon'}"]
    assert _tree(results / "code_pose" / "sweep-epsilon") == committed
    assert not (tmp_path / "runs").exists()
    out = tmp_path / "sweep"
    assert exit_code([*argv, "--saved-only", "--out", str(out)]) == 0
    assert (f"wrote sweep.md, sweep.csv, trend.csv, sweep.png in {out}"
            in capsys.readouterr().err)
    assert (out / "sweep.csv").read_bytes() == (results / "code_pose" / "sweep-epsilon"
                                                / "sweep.csv").read_bytes()


@pytest.fixture
def small_is_large(monkeypatch):
    """Every batch with a run to make counts as one of more than an hour of CPU time."""
    from repro.cli import batches

    monkeypatch.setattr(batches, "CONFIRM_CPU_S", 0.0)


def test_a_large_batch_in_a_script_needs_yes(small_is_large, tmp_path, capsys):
    argv = ["table1", *SHORT, "--runs", "1", "--conditions", "single", "--workers", "1",
            "--root", str(tmp_path / "runs")]
    assert exit_code(argv) == 2
    refused(capsys, "1 runs to make", "CPU time", "--yes", "--dry-run", progress=True)
    assert not (tmp_path / "runs").exists()
    assert exit_code([*argv, "--yes"]) == 0
    assert len(list((tmp_path / "runs").rglob("summary.parquet"))) == 1
    capsys.readouterr()
    assert exit_code(argv) == 0  # nothing left to make: nothing to confirm


@pytest.mark.parametrize("answer, status", [("n\n", 2), ("", 2), ("y\n", 0)])
def test_a_large_batch_on_a_terminal_asks_first(answer, status, small_is_large, tmp_path,
                                                 monkeypatch, capsys):
    import io
    import sys

    from repro.cli import batches

    monkeypatch.setattr(batches, "_on_a_terminal", lambda: True)
    monkeypatch.setattr(sys, "stdin", io.StringIO(answer))
    argv = ["sweep", "cadence", "--values", "10", *SHORT, "--runs", "1", "--conditions",
            "single", "--workers", "1", "--root", str(tmp_path / "runs")]
    assert exit_code(argv) == status
    err = capsys.readouterr().err
    assert "1 runs to make" in err and "start it? [y/N]" in err
    made = list((tmp_path / "runs").rglob("summary.parquet"))
    assert len(made) == (status == 0)
    if status:
        assert "not started" in err.splitlines()[-1]
