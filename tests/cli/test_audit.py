"""`repro audit`: saved results made again by the batch runner, compared as replay does."""

import csv
import shutil

import pytest
import synthetic
from command_line import exit_code, refused
from testdata import TOP

from repro import audit, manifest, results_tree, store
from repro.cli import main


def _runs(root):
    """Every file under a runs root but the timings (what a rerun must leave as it is)."""
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*"))
            if p.is_file() and p.name != "timing.json" and "audit" not in p.parts}


@pytest.fixture(scope="module")
def audited(quick_runs, tmp_path_factory):
    """Two quick runs' results saved, and one of them audited once (its run kept)."""
    top = tmp_path_factory.mktemp("audited")
    results = top / "results"
    for run_dir in sorted(p for p in quick_runs.rglob("seed=*") if p.is_dir()):
        results_tree.save_summary(run_dir, results)
    argv = ["audit", "--results", str(results), "--sample", "1", "--seed", "0",
            "--root", str(top / "runs"), "--workers", "1"]
    code = main(argv)
    return top, results, argv, code


def test_a_saved_quick_run_made_again_through_the_audit_is_identical(audited, capsys):
    top, results, argv, code = audited
    assert code == 0
    with open(top / "runs" / "audit" / "audit.csv", newline="") as file:
        rows = list(csv.DictReader(file))
    assert [(r["profile"], r["condition"], r["outcome"], r["columns"]) for r in rows] == [
        ("quick", "single", "identical", "")]
    assert "| quick | 1 | 1 | 0 | 0 |" in (top / "runs" / "audit" / "audit.md").read_text()
    made = _runs(top / "runs")
    assert len([k for k in made if k.endswith("summary.parquet")]) == 1
    capsys.readouterr()
    assert main(argv) == 0  # again: the run kept under --root is read, none is made
    out, err = capsys.readouterr()
    assert out.startswith("identical ") and "already complete" in err
    assert _runs(top / "runs") == made


def test_a_result_that_is_not_what_the_code_makes_is_named_with_its_columns(audited, capsys):
    top, results, argv, _ = audited
    copy = top / "tampered"
    shutil.copytree(results, copy)
    file = next(copy.rglob("seed=0000.parquet"))
    row, _ = results_tree.read_result(file)
    synthetic.with_values(file, generations=row["generations"] + 1)
    out_dir = top / "report"
    capsys.readouterr()
    assert main(["audit", "--results", str(copy), "--sample", "2", "--root", str(top / "runs"),
                 "--workers", "1", "--out", str(out_dir), "--record"]) == 1
    out, err = capsys.readouterr()
    assert f"differs   {file}: summary: 1 of 1 rows differ" in out and "generations" in out
    assert "note: 2 results to draw from" not in err  # 2 asked, 2 there
    saved, made = row["generations"] + 1, row["generations"]
    with open(out_dir / "audit.csv", newline="") as report:
        outcomes = {r["index"]: (r["outcome"], r["columns"]) for r in csv.DictReader(report)}
    assert outcomes == {"0": ("differs", f"generations {saved} -> {made}"), "1": ("identical", "")}
    listed = manifest.read(copy)
    recorded = {f"differs: generations {saved} -> {made}", "identical"}
    assert listed[file.relative_to(copy).as_posix()].audit in recorded
    assert {e.audit for e in listed.values()} == recorded
    assert {len(e.audited_at) for e in listed.values()} <= {40, len("unknown")}
    assert "| quick | 2 | 0 | 2 | 1 | 1 | generations (1) |" in audit.so_far(copy)


def test_bad_audit_input_is_one_line_and_exit_2_with_nothing_made(audited, tmp_path, capsys):
    _, results, _, _ = audited
    root = tmp_path / "runs"
    common = ["audit", "--results", str(results), "--root", str(root)]
    cases = [
        (["audit", "--sample", "0"], ["--sample", "0"]),
        (["audit", "--results", str(tmp_path / "none"), "--sample", "1"], ["--results"]),
        ([*common, "--sample", "1", "--profiles", "paper,code"], ["paper,code"]),
        ([*common, "--sample", "1", "--profiles", "quick,"], ["--profiles", "quick,"]),
        ([*common, "--sample", "1", "--out", str(results / "report")], ["--out", "--results"]),
        (["audit", "--results", str(results), "--root", str(results / "r"), "--sample", "1"],
         ["--root", "--results"]),
        ([*common, "--sample", "1", "--seed", "-1"], ["--seed", "-1"]),
    ]
    for argv, named in cases:
        assert exit_code(argv) == 2, argv
        refused(capsys, *named)
    broken = tmp_path / "broken"
    shutil.copytree(results, broken)
    next(broken.rglob("seed=0001.parquet")).write_bytes(b"not parquet")
    assert exit_code(["audit", "--results", str(broken), "--root", str(root),
                      "--sample", "2"]) == 2
    refused(capsys, "seed=0001.parquet", progress=True)
    assert not root.exists() and not list(results.rglob("report"))


def test_repro_manifest_lists_each_result_and_refuses_one_no_history_can_date(audited, tmp_path,
                                                                            capsys):
    _, results, _, _ = audited
    copy = tmp_path / "results"
    shutil.copytree(results, copy)
    assert exit_code(["manifest", "--results", str(copy)]) == 0
    assert capsys.readouterr().out.startswith(f"{copy / 'manifest.csv'}: 2 results, 0 made ")
    listed = manifest.read(copy)
    assert sorted(listed) == [f"quick/cadence=10/single/seed=000{i}.parquet" for i in (0, 1)]
    before = (copy / "manifest.csv").read_bytes()
    file = next(copy.rglob("seed=0001.parquet"))
    synthetic.with_provenance(file, {**results_tree.read_result(file)[1], "git_commit": "test"})
    assert exit_code(["manifest", "--results", str(copy)]) == 2
    refused(capsys, "seed=0001.parquet", "'test'")
    assert (copy / "manifest.csv").read_bytes() == before  # nothing written
    assert exit_code(["manifest", "--results", str(tmp_path / "none")]) == 2
    refused(capsys, "--results")


def test_a_run_under_root_made_before_the_fix_is_no_remake_and_is_refused(audited, tmp_path,
                                                                        capsys):
    import subprocess

    from repro import changes

    top, results, _, _ = audited
    parent = subprocess.run(["git", "rev-parse", f"{changes.by_short('c6ae358').commit}^"],
                            cwd=TOP, capture_output=True, text=True).stdout.strip()
    if not parent:
        pytest.skip("no git history of the fix")
    root = tmp_path / "runs"
    shutil.copytree(top / "runs" / "quick", root / "quick")
    kept = next(p for p in root.rglob("seed=*") if p.is_dir())
    summary = kept / "summary.parquet"
    synthetic.with_provenance(summary, {**store.summary_file(summary)[1],
                                        "git_commit": parent, "versions": "repro=0.1.0"})
    assert exit_code(["audit", "--results", str(results), "--sample", "2",
                      "--root", str(root)]) == 2
    refused(capsys, kept, "c6ae358", "--root", progress=True)


def test_a_results_root_inside_the_tree_has_its_runs_made_apart(tmp_path):
    """results/libm holds the paper profile's places with another config: its runs go to
    ROOT/libm, so they do not meet results/paper's under ROOT."""
    top, root = tmp_path / "results", tmp_path / "runs"
    place = "paper/cadence=60/single/seed=0000.parquet"
    assert audit.runs_root(root, top, top / place) == root
    assert audit.runs_root(root, top, top / "libm" / place) == root / "libm"
    assert audit.profile_dir(top, top / "libm" / place) == "libm/paper"
