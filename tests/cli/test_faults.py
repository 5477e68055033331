"""Bad input, round three: each cause found by trying new inputs gets one line and exit 2."""

import shutil

import numpy as np
import pytest
from command_line import exit_code, refused
from testdata import QUICK, TOP

from repro.config import load_profile
from repro.experiment import Run

RUN = ["run", "--profile", str(QUICK), "--condition", "single", "--seed", "0"]


def _copy(runs, tmp_path):
    root = tmp_path / "copy"
    shutil.copytree(runs, root)
    return root


def _run_dir(root, seed=0):
    config = load_profile(QUICK).replace(**{"run.duration_s": 25.0})
    return Run.of(config, "single", seed).place(root)


@pytest.mark.parametrize("argv", [
    [*RUN, "--profile", "/tmp/" + "a" * 300 + ".toml"],
    [*RUN, "--root", "/tmp/" + "a" * 300],
    ["replay", "/tmp/" + "a" * 300],
    ["learning", "/tmp/" + "a" * 300, "--profile", str(QUICK)],
])
def test_a_name_the_system_refuses_is_one_line(argv, capsys):
    assert exit_code(argv) == 2
    refused(capsys, "/tmp/" + "a" * 300)


def test_a_full_stdout_is_one_line(quick_runs, capsys):
    import subprocess
    import sys

    with open("/dev/full", "w") as full:
        done = subprocess.run([sys.executable, "-m", "repro", "persistence", str(quick_runs),
                               "--profile", str(QUICK), "--duration", "25"], stdout=full,
                              stderr=subprocess.PIPE,
                              text=True)
    assert done.returncode == 2
    assert done.stderr.strip() == "repro: error: No space left on device", done.stderr


@pytest.mark.parametrize("text, named", [
    ("foo = " + "[" * 5000 + "]" * 5000, ["{profile}"]),
    ("foo = " + "{a=" * 3000 + "1" + "}" * 3000, ["{profile}"]),
    ("[evolution]\nmutation_scale = 1e308", ["evolution.mutation_scale", "1e+308"]),
    ("[models]\nlearning_rate = 1e308", ["models.learning_rate", "1e+308"]),
    ("[cost]\nevaluation_s = 1e-9\ngeneration_s = 0.0",
     ["cost.evaluation_s", "cost.generation_s", "1e-09"]),
    ("physics = 5", ["physics", "5"]),
])
def test_a_profile_that_cannot_run_is_refused_before_it_runs(tmp_path, capsys, text, named):
    profile = tmp_path / "bad.toml"
    profile.write_text(f'extends = "{QUICK}"\nname = "bad"\n{text}\n')
    assert exit_code([*RUN, "--profile", str(profile), "--root", str(tmp_path)]) == 2
    refused(capsys, *[part.format(profile=profile) for part in named])
    assert not (tmp_path / "bad").exists()


def test_a_deep_set_value_is_one_line(tmp_path, capsys):
    deep = "[" * 3000 + "]" * 3000
    assert exit_code([*RUN, "--root", str(tmp_path), "--set", f"physics.steps={deep}"]) == 2
    refused(capsys, "physics.steps")


def test_extends_of_a_relative_file_is_beside_the_profile(tmp_path, monkeypatch):
    (tmp_path / "p").mkdir()
    (tmp_path / "p" / "base.toml").write_text(f'extends = "{QUICK}"\nname = "base"\n')
    (tmp_path / "p" / "child.toml").write_text('extends = "base.toml"\nname = "child"\n')
    monkeypatch.chdir(tmp_path)  # not the profiles' directory
    assert load_profile(tmp_path / "p" / "child.toml").physics == load_profile(QUICK).physics


def test_a_profile_file_saved_with_a_byte_order_mark_reads(tmp_path):
    (tmp_path / "bom.toml").write_text(f'extends = "{QUICK}"\r\nname = "bom"\r\n',
                                       encoding="utf-8-sig")
    assert load_profile(tmp_path / "bom.toml").physics == load_profile(QUICK).physics


def test_set_that_changes_a_profile_under_its_own_name_is_refused(tmp_path, capsys):
    assert exit_code([*RUN, "--root", str(tmp_path), "--set", "evolution.population=12"]) == 2
    refused(capsys, "--set", "quick", "name=")
    assert not any(tmp_path.iterdir())


def test_a_directory_with_someone_elses_files_is_not_replaced(tmp_path, capsys):
    path = Run.of(load_profile(QUICK), "single", 0).place(tmp_path)
    path.mkdir(parents=True)
    (path / "notes.txt").write_text("mine")
    assert exit_code([*RUN, "--root", str(tmp_path)]) == 2
    refused(capsys, str(path), "notes.txt")
    assert (path / "notes.txt").read_text() == "mine"


def test_studies_refuse_corrupt_runs_and_mixed_configurations(quick_runs, tmp_path, capsys):
    root = _copy(quick_runs, tmp_path)
    summary = _run_dir(root) / "summary.parquet"
    summary.unlink()
    summary.mkdir()
    assert exit_code(["persistence", str(root), "--profile", str(QUICK), "--duration", "25"]) == 2
    refused(capsys, str(summary))
    shutil.rmtree(root)
    root = _copy(quick_runs, tmp_path)
    (_run_dir(root) / "generations.parquet").write_bytes(b"")
    assert exit_code(["learning", str(root), "--profile", str(QUICK), "--duration", "25"]) == 2
    refused(capsys, str(_run_dir(root) / "generations.parquet"))
    shutil.rmtree(root)
    root = _copy(quick_runs, tmp_path)
    shutil.rmtree(_run_dir(root, 1))
    other = tmp_path / "other"  # a run refuses to be made there; copied in, the studies refuse
    assert exit_code([*RUN[:-1], "1", "--root", str(other), "--duration", "20"]) == 0
    shutil.copytree(_run_dir(other, 1), _run_dir(root, 1))
    capsys.readouterr()
    assert exit_code(["persistence", str(root), "--profile", str(QUICK), "--duration", "25"]) == 2
    refused(capsys, "2 configurations", str(_run_dir(root, 1)))


@pytest.mark.parametrize("make", [
    lambda f: f.write_bytes(b""),
    lambda f: f.write_text("0.1 0.2\n"),
    lambda f: np.savez(f.open("wb"), w=np.zeros((1, 44))),
    lambda f: f.write_bytes(np.lib.format.magic(1, 0) + b"{'descr': '<f8', 'fortran_order': "
                            b"False, 'shape': (99999999999, 44), }".ljust(117) + b"\n"),
])
def test_behavior_refuses_an_unreadable_weights_file(tmp_path, capsys, make):
    weights = tmp_path / "w.npy"
    make(weights)
    assert exit_code(["behavior", "--profile", str(QUICK), "--weights", str(weights), "--out",
                      str(tmp_path / "top.png")]) == 2
    refused(capsys, weights)


def test_the_probe_bounds_what_it_would_allocate(capsys):
    assert exit_code(["probe", "--n", "100000000000"]) == 2
    refused(capsys, "--n", "100000000000")


def test_a_closed_stdout_is_one_line():
    import os
    import subprocess
    import sys

    done = subprocess.run([sys.executable, "-m", "repro", "--version"], text=True,
                          stderr=subprocess.PIPE, preexec_fn=lambda: os.close(1))
    assert done.returncode == 2
    assert done.stderr == ("repro: error: standard output is closed; give it a file (> FILE) "
                           "or /dev/null\n")


def test_version(capsys):
    assert exit_code(["--version"]) in (0, None)
    assert capsys.readouterr().out.startswith("repro ")


def test_an_unknown_option_points_to_its_commands_help(capsys):
    assert exit_code(["table1", "--duration", "40"]) == 2
    assert refused(capsys, "--duration 40", "repro table1 --help").startswith("repro table1: ")


# -- a run's place, round four: each is refused before any work ---------------------------------

def test_serve_refuses_a_directory_with_someone_elses_files_before_it_serves(tmp_path, capsys):
    path = Run.of(load_profile(QUICK), "single", 0).place(tmp_path)
    path.mkdir(parents=True)
    (path / "notes.txt").write_text("mine")
    assert exit_code(["serve", "--profile", str(QUICK), "--condition", "single", "--seed", "0",
                      "--root", str(tmp_path), "--port", "0"]) == 2
    refused(capsys, str(path), "notes.txt", "--force")
    assert [p.name for p in path.iterdir()] == ["notes.txt"]


def test_a_batch_refuses_a_run_directory_with_someone_elses_files_before_its_first_run(
        tmp_path, capsys):
    path = Run.of(load_profile(QUICK), "single", 1).place(tmp_path)
    path.mkdir(parents=True)
    (path / "notes.txt").write_text("mine")
    assert exit_code(["table1", "--profile", str(QUICK), "--runs", "2", "--conditions",
                      "single", "--workers", "1", "--root", str(tmp_path)]) == 2
    refused(capsys, str(path), "notes.txt")
    none = Run.of(load_profile(QUICK), "single", 0).place(tmp_path)
    assert not none.exists()  # none made
    assert [p.name for p in path.iterdir()] == ["notes.txt"]


def test_a_batch_leaves_a_file_where_a_run_goes(tmp_path, capsys):
    path = Run.of(load_profile(QUICK), "single", 0).place(tmp_path)
    path.parent.mkdir(parents=True)
    path.write_text("mine")
    assert exit_code(["table1", "--profile", str(QUICK), "--runs", "1", "--conditions",
                      "single", "--workers", "1", "--root", str(tmp_path)]) == 2
    refused(capsys, str(path))
    assert [p.name for p in path.parent.iterdir()] == [path.name]
    assert path.read_text() == "mine"


def test_a_run_copied_to_another_runs_place_is_not_that_run(quick_runs, tmp_path, capsys):
    from repro import provenance, store

    root = _copy(quick_runs, tmp_path)
    shutil.rmtree(_run_dir(root, 1))
    shutil.copytree(_run_dir(root, 0), _run_dir(root, 1))
    assert exit_code(["persistence", str(root), "--profile", str(QUICK), "--duration", "25"]) == 2
    refused(capsys, _run_dir(root, 1), "single run 0")
    config = load_profile(QUICK).replace(**{"run.duration_s": 25.0})
    made = store.read_provenance(_run_dir(quick_runs, 0))
    assert provenance.made_by(made, config, Run.of(config, "single", 0))
    assert not provenance.made_by(made, config, Run.of(config, "single", 1))
    assert not provenance.made_by(made, config, Run.of(config, "allied", 0))
    assert not provenance.made_by({**made, "users": "person"}, config,
                                  Run.of(config, "single", 0))  # people, not the surrogate


def test_saved_only_refuses_runs_of_another_configuration_under_the_profiles_name(
        quick_runs, capsys):
    assert exit_code(["table1", "--profile", str(QUICK), "--runs", "2", "--conditions",
                      "single", "--saved-only", "--root", str(quick_runs)]) == 2
    refused(capsys, "2 complete runs", str(_run_dir(quick_runs, 0)))


def test_table1_refuses_a_directory_where_a_file_goes_and_writes_none(tmp_path, capsys):

    results = TOP / "results"
    (tmp_path / "table1.png").mkdir()
    argv = ["table1", "--saved-only", "--results", str(results), "--runs", "30",
            "--root", str(tmp_path / "runs"), "--out", str(tmp_path)]
    assert exit_code(argv) == 2
    refused(capsys, str(tmp_path / "table1.png"))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["table1.png"]  # md, csv not written


@pytest.mark.parametrize("option", [["--mutants", "2"], ["--mutation", "0.1"]])
def test_the_probes_mutant_options_without_runs_are_refused(option, capsys):
    assert exit_code(["probe", "--profile", str(QUICK), "--n", "10", "--folds", "2",
                      *option]) == 2
    refused(capsys, option[0], "--run")


def test_workers_and_dask_together_are_refused(tmp_path, capsys):
    assert exit_code(["table1", "--profile", str(QUICK), "--runs", "1", "--root", str(tmp_path),
                      "--workers", "1", "--dask", "tcp://127.0.0.1:1"]) == 2
    refused(capsys, "--workers", "--dask")
    assert not any(tmp_path.iterdir())


@pytest.mark.parametrize("extra", [["--workers", "2"], ["--dask", "tcp://localhost:8786"]])
def test_saved_only_with_what_makes_runs_is_refused(extra, tmp_path, capsys):
    assert exit_code(["table1", "--profile", str(QUICK), "--runs", "2", "--saved-only",
                      "--root", str(tmp_path), *extra]) == 2
    refused(capsys, "--saved-only", extra[0])


@pytest.mark.parametrize("saved_only", [True, False])
def test_a_directory_in_a_results_place_is_not_a_missing_result(saved_only, tmp_path, capsys):

    place = Run.of(load_profile(QUICK), "single", 0).result_file(tmp_path / "results")
    (place / "inside").mkdir(parents=True)
    argv = ["table1", "--profile", str(QUICK), "--runs", "1",
            "--conditions", "single", "--results", str(tmp_path / "results"),
            "--root", str(tmp_path / "runs"), *(["--saved-only"] if saved_only else [])]
    assert exit_code(argv) == 2
    refused(capsys, str(place), progress=True)
    assert [p.name for p in place.iterdir()] == ["inside"]
    assert not (tmp_path / "runs").exists() or not any((tmp_path / "runs").rglob("*.parquet"))


def test_a_probe_variant_outside_the_physics_is_refused(capsys):
    assert exit_code(["probe", "--profile", str(QUICK), "--n", "10", "--folds", "2",
                      "--variant", "physics.steps=100,evolution.population=20"]) == 2
    refused(capsys, "--variant", "evolution.population")


@pytest.mark.parametrize("argv", [
    ["plot", "{run}", "--out", "{run}/fig.png"],
    ["probe", "--profile", str(QUICK), "--n", "10", "--folds", "2", "--out",
     "{run}/summary.parquet", "--force"],
    ["table1", "--profile", str(QUICK), "--runs", "1", "--conditions", "single", "--saved-only",
     "--root", "{root}", "--out", "{run}/tables"],
])
def test_nothing_is_written_into_a_run_directory(argv, quick_runs, tmp_path, capsys):
    root = _copy(quick_runs, tmp_path)
    run = _run_dir(root)
    before = {p.name: p.read_bytes() for p in run.iterdir()}
    argv = [a.format(run=run, root=root) for a in argv]
    assert exit_code(argv) == 2
    said = refused(capsys, argv[argv.index("--out") + 1])
    assert said.count(str(run)) >= 2, said  # the run it would be in, besides the --out
    assert {p.name: p.read_bytes() for p in run.iterdir()} == before


def test_the_probe_refuses_runs_of_another_profile(quick_runs, capsys):
    run = str(_run_dir(quick_runs))
    assert exit_code(["probe", "--n", "10", "--folds", "2", "--run", run]) == 2
    refused(capsys, f"--run {run}", "paper", "--profile")


def test_behavior_makes_its_default_place(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    np.save(tmp_path / "w.npy", np.zeros((1, 44)))
    assert exit_code(["behavior", "--profile", str(QUICK), "--weights", "w.npy"]) == 0
    assert (tmp_path / "runs" / "w-topview.png").stat().st_size > 0


def test_a_profile_file_extending_another_must_name_itself(tmp_path, capsys):
    profile = tmp_path / "mine.toml"
    profile.write_text(f'extends = "{QUICK}"\n[evolution]\npopulation = 12\n')
    assert exit_code([*RUN, "--profile", str(profile), "--root", str(tmp_path / "r")]) == 2
    refused(capsys, str(profile), "name")
    assert not (tmp_path / "r").exists()


def test_set_may_not_name_a_changed_profile_after_another_profile(tmp_path, capsys):
    assert exit_code([*RUN, "--set", "name=paper", "--root", str(tmp_path / "r")]) == 2
    refused(capsys, "--set name=paper")
    assert not (tmp_path / "r").exists()


@pytest.mark.parametrize("option, text, named", [
    ("--set", "", ["KEY=VALUE", "''"]),
    ("--variant", "", ["KEY=VALUE", "''"]),
    ("--set", "name=n4,physics.steps=200,physics.steps=300",
     ["physics.steps", "'name=n4,physics.steps=200,physics.steps=300'"]),
])
def test_an_empty_or_doubled_override_is_refused(option, text, named, capsys):
    assert exit_code(["probe", "--profile", str(QUICK), "--n", "10", "--folds", "2",
                      option, text]) == 2
    refused(capsys, *named)


@pytest.mark.parametrize("argv", [
    [*RUN, "--jobs", "1025"],
    ["table1", "--profile", str(QUICK), "--runs", "1", "--conditions", "single",
     "--workers", "1025"],
])
def test_more_processes_than_open_files_allow_are_refused_before_any_run(argv, tmp_path,
                                                                          capsys):
    assert exit_code([*argv, "--root", str(tmp_path / "r")]) == 2
    refused(capsys, argv[-2], "1025")
    assert not (tmp_path / "r").exists()


def test_calibrate_bounds_its_runs_before_it_plans_them(monkeypatch, capsys):
    from repro.events import calibrate

    monkeypatch.setattr(calibrate, "calibrate", lambda *a, **k: pytest.fail("it calibrated"))
    assert exit_code(["calibrate", "--profile", str(QUICK), "--runs", "1001"]) == 2
    refused(capsys, "--runs", "1001")


def test_saved_only_with_no_cadence_of_runs_is_the_error_alone(tmp_path, capsys):
    assert exit_code(["sweep", "cadence", "--values", "10,20,40", "--profile", str(QUICK),
                      "--runs", "1", "--saved-only", "--root", str(tmp_path / "r")]) == 2
    refused(capsys, "--saved-only", "--values 10,20,40")  # no note per value


def test_an_empty_dask_address_is_refused_not_read_as_the_current_directory(tmp_path, capsys):
    assert exit_code(["table1", "--profile", str(QUICK), "--runs", "1", "--root",
                      str(tmp_path / "r"), "--dask", ""]) == 2
    refused(capsys, "argument --dask:", "empty")


def test_every_set_is_applied_at_once_and_each_key_once(capsys):
    probe = ["probe", "--profile", str(QUICK), "--n", "10", "--folds", "2", "--jobs", "1"]
    assert exit_code([*probe, "--set", "physics.steps=100", "--set",
                      "physics.middle_step=50"]) == 0  # not checked at steps=100 alone
    capsys.readouterr()
    assert exit_code([*probe, "--set", "physics.steps=100", "--set", "physics.steps=120"]) == 2
    refused(capsys, "physics.steps", "--set")


@pytest.mark.parametrize("key, option", [("clients.cadence_s", ["--cadence", "30"]),
                                         ("run.duration_s", ["--duration", "30"])])
def test_a_key_set_by_set_and_by_its_own_option_is_refused(key, option, tmp_path, capsys):
    assert exit_code([*RUN, "--root", str(tmp_path / "r"), "--set", f"name=q2,{key}=20",
                      *option]) == 2
    refused(capsys, option[0], f"--set {key}")
    assert not (tmp_path / "r").exists()


@pytest.mark.parametrize("extends, read", [("5", "5"), ("['paper']", "['paper']"),
                                           ("{ name = 'paper' }", "{'name': 'paper'}")])
def test_extends_that_is_not_a_name_says_so(extends, read, tmp_path, capsys):
    profile = tmp_path / "bad.toml"
    profile.write_text(f'extends = {extends}\nname = "bad"\n')
    assert exit_code([*RUN, "--profile", str(profile), "--root", str(tmp_path / "r")]) == 2
    refused(capsys, str(profile), "extends", read)


def test_a_sweep_going_elsewhere_that_fails_is_the_error_alone(tmp_path, capsys):
    results = tmp_path / "results" / "quick"
    (results / "cadence=10" / "single").mkdir(parents=True)
    (results / "cadence=10" / "single" / "seed=0000.parquet").write_bytes(b"")  # a broken one
    (results / "sweep.csv").write_text("cadence_s,condition\n20,single\n")  # more than --values
    assert exit_code(["sweep", "cadence", "--values", "10", "--profile", str(QUICK), "--runs", "1",
                      "--conditions", "single", "--saved-only",
                      "--results", str(tmp_path / "results"), "--root", str(tmp_path / "r")]) == 2
    refused(capsys, str(results / "cadence=10" / "single" / "seed=0000.parquet"))  # no note


@pytest.fixture(scope="module")
def no_generation(tmp_path_factory):
    """A quick run stopped before its first generation."""
    root = tmp_path_factory.mktemp("short")
    assert exit_code([*RUN, "--root", str(root), "--duration", "0.001", "--jobs", "1"]) == 0
    return next(root.rglob("seed=0000"))


def test_plot_of_a_run_without_generations_is_one_line_and_writes_nothing(no_generation,
                                                                          capsys):
    assert exit_code(["plot", str(no_generation)]) == 2
    refused(capsys, str(no_generation), "--duration")
    assert not list(no_generation.parent.glob("*.png"))


def test_the_probe_of_runs_without_generations_does_not_ask_for_mutants(no_generation, capsys):
    assert exit_code(["probe", "--profile", str(QUICK), "--n", "10", "--folds", "2", "--jobs",
                      "1", "--run", str(no_generation)]) == 2
    assert "--mutants" not in refused(capsys, "--run", "0", "--folds 2")


def test_an_output_file_inside_a_run_directory_is_named_in_the_refusal(quick_runs, tmp_path,
                                                                       capsys):
    np.save(tmp_path / "w.npy", np.zeros((1, 44)))
    run = _run_dir(quick_runs)
    assert exit_code(["behavior", "--profile", str(QUICK), "--weights", str(tmp_path / "w.npy"),
                      "--out", str(run / "top.png")]) == 2
    said = refused(capsys, str(run / "top.png"))
    assert said.count(str(run)) >= 2, said  # the run it would be in, besides the --out
    assert not (run / "top.png").exists()


def test_plot_stopped_in_its_physics_leaves_neither_figure(quick_runs, monkeypatch, capsys):
    from repro import physics

    def stop(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(physics, "evaluate_many", stop)
    run = _run_dir(quick_runs)
    assert exit_code(["plot", str(run)]) == 130
    assert capsys.readouterr().err.strip() == "repro: interrupted; nothing was written"
    assert not list(run.parent.glob("*.png"))
