"""Bad input and bad output places: one line on stderr, exit 2, before any run starts."""

import os
import shutil
import sys
from pathlib import Path

import numpy as np
import pytest
from command_line import exit_code, refused
from testdata import QUICK as QUICK_PATH
from testdata import TOP

from repro import jobs, store
from repro.cli import main
from repro.experiment import Cell, Run

QUICK = str(QUICK_PATH)
UNWRITABLE = Path("/proc/repro-no-such-place/runs")  # /proc takes no new entries, even as root


def _profile(tmp_path, text):
    path = tmp_path / "profile.toml"
    name = "" if "name =" in text else 'name = "bad"\n'
    path.write_text(f'extends = "{QUICK}"\n{name}{text}')
    return str(path)


@pytest.mark.parametrize("argv, named", [
    (["run", "--condition", "single", "--seed", "99999999999999999999"],
     ["--seed", "99999999999999999999"]),
    (["run", "--condition", "single", "--seed", "1", "--cadence", "inf"], ["--cadence", "inf"]),
    (["run", "--condition", "single", "--seed", "1", "--cadence", "nan"], ["--cadence", "nan"]),
    (["run", "--condition", "single", "--seed", "1", "--cadence", "1e300"],
     ["clients.cadence_s", "1e+300"]),
    (["run", "--condition", "single", "--seed", "1", "--duration", "inf"],
     ["--duration", "inf"]),
    (["table1", "--runs", "100000000000"], ["--runs", "100000000000"]),
    (["sweep", "cadence", "--values", "15,inf"], ["--values", "15,inf"]),
    (["sweep", "cadence", "--values", "15,1e300", "--runs", "1"],
     ["--values", "clients.cadence_s", "1e+300"]),
    (["sweep", "cadence", "--values", "1_0"], ["--values", "1_0"]),
    (["sweep", "cadence", "--values", "5,,10"], ["--values", "5,,10"]),
    (["sweep", "cadence", "--values", "60,"], ["--values", "60,"]),
    (["sweep", "cadence", "--values", "60,60.0"], ["--values", "60,60.0"]),
    (["table1", "--conditions", "single,single"], ["--conditions", "single,single"]),
    (["table1", "--conditions", "single,,allied"], ["--conditions", "single,,allied"]),
    (["table1", "--runs", "1_0"], ["--runs", "1_0"]),
])
def test_bad_numbers_are_one_line_before_any_run(argv, named, tmp_path, capsys):
    root = tmp_path / "runs"
    assert exit_code([*argv, "--profile", QUICK, "--root", str(root)]) == 2
    refused(capsys, *named)
    assert not root.exists()


@pytest.mark.parametrize("text, named", [
    ("[clients]\ncadence_s = nan\n", ["clients.cadence_s", "nan"]),
    ("[evolution]\nmutation_scale = inf\n", ["evolution.mutation_scale", "inf"]),
    ('name = "../../x"\n', ["name", "'../../x'"]),
])
def test_bad_profiles_are_one_line(text, named, tmp_path, capsys):
    root = tmp_path / "a" / "b" / "runs"
    root.mkdir(parents=True)
    profile = _profile(tmp_path, text)
    assert exit_code(["run", "--condition", "single", "--seed", "0", "--profile", profile,
                      "--root", str(root)]) == 2
    refused(capsys, *named)
    assert sorted(p.name for p in tmp_path.rglob("*")) == ["a", "b", "profile.toml", "runs"]


@pytest.mark.parametrize("command", [
    ["run", "--condition", "single", "--seed", "0"],
    ["table1", "--runs", "1", "--workers", "1"],
    ["sweep", "cadence", "--values", "10", "--runs", "1", "--workers", "1"],
])
@pytest.mark.parametrize("place", ["file", "under_file", "unwritable"])
def test_a_bad_root_is_one_line_before_any_run(command, place, tmp_path, capsys):
    (tmp_path / "file").write_text("")
    root = {"file": tmp_path / "file", "under_file": tmp_path / "file" / "runs",
            "unwritable": UNWRITABLE}[place]
    assert exit_code([*command, "--profile", QUICK, "--root", str(root)]) == 2
    refused(capsys, f"--root {root}")
    assert (tmp_path / "file").read_text() == ""


@pytest.mark.parametrize("argv, argument", [
    (["replay", ""], "run_dir"), (["plot", " "], "target"), (["persistence", ""], "root"),
    (["paired", "results", ""], "b"), (["table1", "--root", ""], "--root"),
    (["sweep", "cadence", "--values", "10", "--results", ""], "--results")])
def test_an_empty_path_is_refused_not_read_as_the_current_directory(argv, argument, capsys):
    assert exit_code(argv) == 2
    refused(capsys, f"argument {argument}:", "empty")


@pytest.mark.parametrize("command", [["table1", "--runs", "1"],
                                     ["sweep", "cadence", "--values", "10", "--runs", "1"]])
@pytest.mark.parametrize("place", ["out", "results_layout"])
def test_every_place_a_batch_writes_is_checked_before_its_first_run(command, place, tmp_path,
                                                                   capsys):
    results = tmp_path / "results"
    results.mkdir()
    (results / "quick").write_text("")  # where the profile's summaries would go
    option = {"out": ["--out", str(tmp_path / "file" / "out")],
              "results_layout": ["--results", str(results)]}[place]
    (tmp_path / "file").write_text("")
    assert exit_code([*command, "--profile", QUICK, "--workers", "1", "--root",
                      str(tmp_path / "runs"), *option]) == 2
    refused(capsys, *{"out": ["--out", str(tmp_path / "file" / "out")],
                      "results_layout": [str(results / "quick")]}[place])
    assert not (tmp_path / "runs").exists()


def test_table1_checks_its_results_place_first(tmp_path, capsys):
    assert exit_code(["table1", "--runs", "1", "--profile", QUICK, "--root",
                      str(tmp_path / "runs"), "--results", str(UNWRITABLE)]) == 2
    refused(capsys, f"--results {UNWRITABLE}")
    assert not (tmp_path / "runs").exists()


@pytest.fixture
def quick_run(quick_runs):
    """Quick single run 0 (tests/cli/conftest.py): copy it to change it."""
    return next(quick_runs.rglob("seed=0000"))


def test_plot_refuses_an_unwritable_place_and_keeps_its_figures(quick_run, tmp_path, capsys):
    run = tmp_path / "seed=0000"
    shutil.copytree(quick_run, run)
    assert exit_code(["plot", str(run), "--out", str(UNWRITABLE / "f.png")]) == 2
    refused(capsys, str(UNWRITABLE / "f.png"))
    assert main(["plot", str(run)]) == 0
    figure = tmp_path / "seed=0000-figure5.png"  # beside the run, which stays as it was
    assert sorted(p.name for p in run.iterdir()) == sorted(p.name for p in quick_run.iterdir())
    before = figure.read_bytes()
    figure.write_bytes(b"mine")
    assert exit_code(["plot", str(run)]) == 2
    refused(capsys, str(figure), "--force")
    assert figure.read_bytes() == b"mine"
    assert main(["plot", str(run), "--force"]) == 0
    assert figure.read_bytes() == before


@pytest.mark.parametrize("weights, named", [
    (np.zeros(43), ["(1, 43)"]),
    (np.full(44, np.nan), ["nan"]),
    (np.array(["a"] * 44), ["<U1"]),
])
def test_behavior_checks_the_weights(weights, named, tmp_path, capsys):
    np.save(tmp_path / "w.npy", weights)
    out = tmp_path / "b.png"
    assert exit_code(["behavior", "--weights", str(tmp_path / "w.npy"), "--out", str(out)]) == 2
    refused(capsys, str(tmp_path / "w.npy"), *named)
    assert not out.exists()


def test_behavior_draws_and_plot_behavior_still_does_with_a_note(tmp_path, capsys):
    np.save(tmp_path / "w.npy", np.zeros((2, 44)))
    new, old = tmp_path / "new.png", tmp_path / "old.png"
    argv = ["--weights", str(tmp_path / "w.npy"), "--profile", QUICK, "--out"]
    assert main(["behavior", *argv, str(new)]) == 0
    assert capsys.readouterr().err == ""
    assert main(["plot", "behavior", *argv, str(old)]) == 0
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "deprecated" in err and "repro behavior" in err, err
    assert old.read_bytes() == new.read_bytes()


def test_bench_outside_a_source_checkout_is_one_line(tmp_path, monkeypatch, capsys):
    import repro.cli.studies

    monkeypatch.setattr(repro.cli.studies, "BENCHMARKS", tmp_path / "benchmarks")
    monkeypatch.delitem(sys.modules, "benchmarks", raising=False)
    assert exit_code(["bench"]) == 2
    refused(capsys, str(tmp_path / "benchmarks"))
    assert "benchmarks" not in sys.modules
    monkeypatch.undo()
    assert exit_code(["bench", "no_such_bench"]) == 2
    refused(capsys, "no_such_bench")


def test_replay_checks_the_recorded_seed(quick_run, tmp_path, capsys):
    tables = store.read_run(quick_run)
    provenance = store.read_provenance(quick_run)
    copy = tmp_path / "seed=0000"
    # integrity intact (written by the store), but the recorded seed is not this run's
    store.write_run(copy, {n: t.replace_schema_metadata() for n, t in tables.items()},
                    provenance={**provenance, "seed": "1,2,3,4"}, timing={})
    assert main(["replay", str(copy)]) == 2
    refused(capsys, "1,2,3,4", str(copy))


def test_replay_of_a_flipped_provenance_is_one_line(quick_run, tmp_path, capsys):
    copy = tmp_path / "seed=0000"
    shutil.copytree(quick_run, copy)
    file = copy / "summary.parquet"
    data = file.read_bytes()
    assert data.count(b'"cadence_s":10.0') == 1
    file.write_bytes(data.replace(b'"cadence_s":10.0', b'"cadence_s":11.0'))
    assert main(["replay", str(copy)]) == 2
    refused(capsys, str(file))


def _always_fails(config, task, jobs=1):
    raise RuntimeError("no")


def test_a_failed_sweep_leaves_no_empty_directories(tmp_path, monkeypatch, capsys):
    real = jobs.run_tasks
    monkeypatch.setattr(jobs, "run_tasks",
                        lambda *a, **k: real(*a, **{**k, "compute": _always_fails}))
    root = tmp_path / "runs"
    root.mkdir()
    assert main(["sweep", "cadence", "--values", "10,20", "--runs", "1", "--workers", "1",
                 "--profile", QUICK, "--root", str(root)]) == 2
    refused(capsys, "6 of 6", str(root), progress=True)
    assert os.listdir(root) == []
    kept = root / "quick" / "cadence=10" / "mine.txt"  # a profile folder there already
    kept.parent.mkdir(parents=True)
    kept.write_text("a file of the user's")
    assert main(["sweep", "cadence", "--values", "10,20", "--runs", "1", "--workers", "1",
                 "--profile", QUICK, "--root", str(root)]) == 2
    assert sorted(str(p.relative_to(root)) for p in root.rglob("*")) == [
        "quick", "quick/cadence=10", "quick/cadence=10/mine.txt"]


def test_a_run_computed_elsewhere_is_one_line(tmp_path, capsys):
    root = tmp_path / "runs"
    path = Run(Cell("quick", 10.0), "single", 0).place(root)
    with store.claim(path):
        assert main(["run", "--profile", QUICK, "--root", str(root), "--condition", "single",
                     "--seed", "0"]) == 2
    refused(capsys, str(path))


@pytest.mark.parametrize("argv, named", [
    (["run", "--condition", "single", "--seed", "0", "--root", ""], ["--root", "empty"]),
    (["table1", "--runs", "1", "--root", " "], ["--root", "empty"]),
    (["table1", "--runs", "1", "--dask", "README.md"], ["README.md"]),
    (["bench", "../repro/cli"], ["../repro/cli"]),
])
def test_bad_places_and_names_are_one_line(argv, named, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(TOP)  # README.md is a file, not a scheduler file
    before = sorted(p.name for p in Path.cwd().iterdir())
    assert exit_code([*argv[:1], *argv[1:], "--profile", QUICK][: None if argv[0] != "bench"
                                                                   else len(argv)]) == 2
    refused(capsys, *named)
    assert sorted(p.name for p in Path.cwd().iterdir()) == before


@pytest.mark.parametrize("out, named", [
    ("figure.txt", ["*.png"]), ("missing/figure.png", []), ("w.npy/figure.png", []),
    ("d.png", []),
])
def test_a_figure_goes_only_where_it_can(out, named, tmp_path, capsys):
    weights = tmp_path / "w.npy"
    np.save(weights, np.zeros((2, 44)))
    (tmp_path / "d.png").mkdir()
    target = tmp_path / out
    assert exit_code(["behavior", "--weights", str(weights), "--out", str(target)]) == 2
    refused(capsys, target, *named)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d.png", "w.npy"]


def test_behavior_refuses_an_empty_set_of_controllers(tmp_path, capsys):
    weights = tmp_path / "none.npy"
    np.save(weights, np.zeros((0, 44)))
    assert exit_code(["behavior", "--weights", str(weights), "--out",
                      str(tmp_path / "f.png")]) == 2
    refused(capsys, str(weights), "(0, 44)")


@pytest.mark.parametrize("where", ["missing", "directory", "existing"])
def test_probe_checks_its_out_file_before_it_computes(where, tmp_path, capsys):
    out = {"missing": tmp_path / "no" / "t.md", "directory": tmp_path,
           "existing": tmp_path / "t.md"}[where]
    if where == "existing":
        out.write_text("mine")
    assert exit_code(["probe", "--n", "10", "--folds", "2", "--out", str(out)]) == 2
    refused(capsys, out, *{"existing": ["--force"]}.get(where, []))
    if where == "existing":
        assert out.read_text() == "mine"
