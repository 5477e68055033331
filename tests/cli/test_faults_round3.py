"""Bad input and faults, round three: files no check reads, tables given to --set, studies
that trace back. Each case gets a correct result, or one line and exit status 2."""

import sys
import time

import numpy as np
import pytest
from command_line import exit_code, refusal, refused
from testdata import QUICK, TOP

from repro.config import load_profile
from repro.experiment import Run


@pytest.mark.parametrize("timing", ['{"cpu_s": Infinity}', '{"cpu_s": NaN}', "garbage",
                                    '{"cpu_s": -5}', '{"cpu_s": "fast"}'])
@pytest.mark.slow
def test_a_timing_file_edited_by_hand_does_not_stop_a_batch(timing, tmp_path, capsys):
    root = tmp_path / "runs"
    argv = ["--profile", str(QUICK), "--root", str(root)]
    assert exit_code(["run", "--condition", "single", "--seed", "0", *argv]) == 0
    run = Run.of(load_profile(QUICK), "single", 0).place(root)
    (run / "timing.json").write_text(timing)
    capsys.readouterr()
    assert exit_code(["table1", "--conditions", "single", "--runs", "2", "--workers", "1",
                      *argv]) == 0
    err = capsys.readouterr().err
    assert "1 runs to do" in err and "rough, from a physics probe" in err, err


@pytest.mark.parametrize("text", ["physics={steps=150, middle_step=75}",
                                  "physics={steps=150},physics.middle_step=75",
                                  "physics.steps=150, physics.middle_step=75"])
def test_a_table_given_to_set_merges_into_the_profile_key_by_key(text):
    import argparse

    from repro.cli.options import config_of

    args = argparse.Namespace(profile=str(QUICK), set=[text], writes=False)
    expected = load_profile(QUICK).replace(**{"physics.steps": 150, "physics.middle_step": 75})
    assert config_of(args) == expected


def test_a_comma_inside_quotes_is_part_of_the_value():
    from repro.cli.options import overrides

    assert overrides('run.success_rule="any_step",name="a, b=c"') == {
        "run.success_rule": "any_step", "name": "a, b=c"}


def test_calibration_runs_that_make_no_generation_are_one_line(capsys):
    assert exit_code(["calibrate", "--profile", str(QUICK), "--set", "run.duration_s=0.1",
                      "--runs", "1", "--rounds", "1", "--workers", "1"]) == 2
    refused(capsys, "single", "0.1 s", progress=True)


def test_a_study_named_to_the_benchmarks_package_is_one_line(capsys):
    from benchmarks.__main__ import main

    with pytest.raises(SystemExit) as stop:
        main(["heritability"])
    assert stop.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].endswith("heritability is not one of make bench's benchmarks; a study runs "
                            "as python -m benchmarks.heritability (see its --help)")


def test_the_ode_pair_without_libode_is_one_line(monkeypatch, capsys):
    from benchmarks import ode_pair

    monkeypatch.setattr(ode_pair, "MISSING", "the ODE library is not installed: make ode")
    assert ode_pair.main([]) == 2
    assert capsys.readouterr().err == "ode_pair: the ODE library is not installed: make ode\n"


def test_the_probe_of_robots_that_all_end_alike_warns_of_nothing_and_shows_no_nan(capsys):
    import warnings

    from repro import probe

    rng = np.random.default_rng(0)
    features, same = rng.normal(size=(20, 6)), np.zeros(20)  # e.g. motors without force
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        value = probe.pairwise_accuracy(features, same, np.arange(20) % 5, rng,
                                        quadratic=False)
    assert np.isnan(value) and probe._cell(value) == "-"


@pytest.mark.parametrize("change", [["--duration", "60"], "file"])
def test_a_run_beside_runs_of_another_configuration_of_its_name_is_refused(change, tmp_path,
                                                                            capsys):
    root = tmp_path / "runs"
    argv = ["run", "--condition", "single", "--root", str(root)]
    assert exit_code([*argv, "--seed", "0", "--profile", str(QUICK), "--duration", "25"]) == 0
    if change == "file":  # a profile file under the quick profile's name, other physics
        other = tmp_path / "mine.toml"
        other.write_text(f'extends = "{QUICK}"\nname = "quick"\n[physics]\nmotor_force = 1.0\n')
        change = ["--profile", str(other), "--duration", "25"]
    else:
        change = ["--profile", str(QUICK), *change]
    capsys.readouterr()
    assert exit_code([*argv, "--seed", "1", *change]) == 2
    refused(capsys, Run.of(load_profile(QUICK), "single", 0).place(root))
    assert not Run.of(load_profile(QUICK), "single", 1).place(root).exists()


@pytest.mark.parametrize("command", ["table1", "sweep"])
def test_a_directory_where_a_table_goes_is_refused_before_any_run(command, tmp_path, capsys):
    results = tmp_path / "results"
    if command == "table1":
        argv = ["table1", "--runs", "1", "--conditions", "single"]
        blocked = results / "quick" / "cadence=10" / "table1.md"
    else:
        argv = ["sweep", "cadence", "--values", "10", "--runs", "1", "--conditions", "single"]
        blocked = results / "quick" / "sweep.csv"
    blocked.mkdir(parents=True)
    assert exit_code([*argv, "--profile", str(QUICK), "--workers", "1", "--results",
                      str(results), "--root", str(tmp_path / "runs")]) == 2
    refused(capsys, blocked)
    assert not (tmp_path / "runs").exists() and not list(results.rglob("*.parquet"))


def test_a_plan_is_checked_against_each_directory_listed_once(tmp_path, monkeypatch):
    import os

    from repro import jobs

    config = load_profile(QUICK)
    tasks = jobs.plan(root=tmp_path, config=config, conditions=["single", "allied"], runs=5000)
    for task in (tasks[0], tasks[2], tasks[5001]):
        task.place(tmp_path).mkdir(parents=True)
    (tasks[3].place(tmp_path).parent / "seed=0003.parquet").write_bytes(b"")
    listed = []
    real = os.listdir
    monkeypatch.setattr(os, "listdir", lambda p: listed.append(p) or real(p))
    assert jobs.existing(tasks, tmp_path) == [tasks[0], tasks[2], tasks[5001]]
    assert jobs.existing(tasks, tmp_path, suffix=".parquet") == [tasks[3]]
    assert len(listed) == 4  # two conditions, twice


@pytest.mark.parametrize("how", ["symlink", "read-only"])
@pytest.mark.slow
def test_force_over_a_symlinked_or_read_only_run_leaves_nothing_behind(how, tmp_path, capsys):
    import os
    import shutil
    import stat

    if how == "read-only" and os.geteuid() == 0:
        pytest.skip("root may unlink in a read-only directory: the case does not arise")
    root = tmp_path / "runs"
    argv = ["run", "--condition", "single", "--seed", "0", "--profile", str(QUICK),
            "--root", str(root), "--duration", "25"]
    assert exit_code(argv) == 0
    path = Run.of(load_profile(QUICK), "single", 0).place(root)
    if how == "symlink":
        elsewhere = tmp_path / "elsewhere"
        shutil.move(path, elsewhere)
        path.symlink_to(elsewhere, target_is_directory=True)
    else:
        for entry in [*path.iterdir(), path]:
            entry.chmod(stat.S_IRUSR | stat.S_IXUSR)
    assert exit_code([*argv, "--force"]) == 0
    assert sorted(p.name for p in path.parent.iterdir()) == ["seed=0000"]
    assert path.is_dir() and not path.is_symlink()


def _studies(root):
    """The studies of ``root``'s runs (made at 25 virtual seconds)."""
    return [["persistence", str(root), "--duration", "25"],
            ["learning", str(root), "--duration", "25"]]


def test_studies_refuse_a_copy_of_a_run_under_another_name(quick_runs, tmp_path, capsys):
    import shutil

    root = tmp_path / "copy"
    shutil.copytree(quick_runs, root)
    run = Run.of(load_profile(QUICK), "single", 0).place(root)
    shutil.copytree(run, run.with_name("seed=00000"))
    for argv in _studies(root):
        capsys.readouterr()
        assert exit_code([*argv, "--profile", str(QUICK)]) == 2
        refused(capsys, run.with_name("seed=00000"))


def test_a_set_that_cannot_change_what_a_study_reads_is_refused(quick_runs, capsys):
    for argv in _studies(quick_runs):
        capsys.readouterr()
        assert exit_code([*argv, "--profile", str(QUICK), "--set", "physics.steps=500"]) == 2
        refused(capsys, "--set physics.steps", argv[0])


def test_processes_are_capped_at_the_controllers_evaluated_at_once(monkeypatch):
    import argparse

    from repro import evaluations
    from repro.cli.options import evaluations_of

    made = []
    monkeypatch.setattr(evaluations, "Evaluations", lambda jobs: made.append(jobs))
    evaluations_of(argparse.Namespace(jobs=1024), most=30)
    evaluations_of(argparse.Namespace(jobs=3), most=30)
    evaluations_of(argparse.Namespace(jobs=8), most=0)
    assert made == [30, 3, 1]


def test_persistence_of_a_run_of_no_generation_says_dash_not_nan(tmp_path, capsys):
    assert exit_code(["run", "--profile", str(QUICK), "--condition", "single", "--seed", "0",
                      "--duration", "0.001", "--root", str(tmp_path)]) == 0
    capsys.readouterr()
    assert exit_code(["persistence", str(tmp_path), "--profile", str(QUICK), "--duration",
                      "0.001"]) == 0
    out = capsys.readouterr().out
    assert "| single | 1 | - | - | 0 (0-0) | 0 (0) |" in out and "nan" not in out


@pytest.mark.parametrize("study", ["persistence", "learning"])
def test_a_study_of_a_root_that_is_not_there_says_so(study, tmp_path, capsys):
    assert exit_code([study, str(tmp_path / "nothere"), "--profile", str(QUICK)]) == 2
    refused(capsys, tmp_path / "nothere")


def test_a_second_serve_without_seed_takes_the_next_free_index(tmp_path):
    from repro import store
    from repro.cli.runs import free_index

    config = load_profile(QUICK)
    first = Run.of(config, "single", 0).place(tmp_path)
    assert free_index(config, "single", tmp_path) == 0
    with store.claim(first, wait=False):  # the first session serves seed 0, not written yet
        assert store.claimed(first) and free_index(config, "single", tmp_path) == 1
    assert not store.claimed(first) and free_index(config, "single", tmp_path) == 0


@pytest.mark.parametrize(("limit", "said"), [
    (("RLIMIT_NOFILE", 20), ["20", "ulimit -n"]),
    (("RLIMIT_AS", 400_000 * 1024), ["391 MiB", "ulimit -v"]),
])
def test_a_process_limit_too_low_is_named_in_the_one_line(limit, said, tmp_path):
    import resource
    import subprocess
    import sys

    name, value = limit

    def lowered():
        resource.setrlimit(getattr(resource, name), (value, value))

    done = subprocess.run([sys.executable, "-m", "repro", "run", "--profile", str(QUICK),
                           "--condition", "single", "--seed", "0", "--duration", "5", "--root",
                           str(tmp_path)], capture_output=True, text=True, preexec_fn=lowered)
    assert done.returncode == 2
    refusal(done.stderr, *said, progress=True)
    assert not list(tmp_path.glob("*/*/*/seed=*"))


def test_a_stop_inside_a_callback_from_c_is_raised_again_not_lost():
    """ctypes swallows an exception raised in a callback (numba's compiler calls back into
    llvmlite's Python): a SIGTERM there once let a batch run to its end with exit 0."""
    import signal
    import threading

    from repro import cli

    came = threading.Event()
    before = signal.signal(signal.SIGTERM, lambda *_: came.set())
    try:
        fake = compile("def notify(handler):\n    return handler(15, sys._getframe())\n",
                       "/x/llvmlite/binding/executionengine.py", "exec")
        scope = {"sys": __import__("sys")}
        exec(fake, scope)
        assert scope["notify"](cli._on_sigterm) is None  # not raised inside the callback
        deadline = time.monotonic() + 5
        while not came.is_set() and time.monotonic() < deadline:
            time.sleep(0.01)  # the main thread takes the signal between bytecodes
        assert came.is_set()
    finally:
        signal.signal(signal.SIGTERM, before)
    with pytest.raises(cli.Terminated):
        cli._on_sigterm(signal.SIGTERM, sys._getframe())


@pytest.mark.parametrize("argv", [
    ["table1", "--runs", "1", "--conditions", "single", "--workers", "2"],
    ["run", "--condition", "single", "--seed", "0", "--jobs", "2"],
])
def test_workers_that_cannot_start_are_one_line_and_exit_2_at_once(argv, tmp_path):
    """A user who may not execute the interpreter the workers are spawned with: the batch once
    exited 0 with no output (multiprocessing's broken pipe taken for stdout's), or hung."""
    import subprocess

    interpreter = tmp_path / "python"
    interpreter.write_text("#!/bin/sh\nexit 126\n")
    interpreter.chmod(0o644)  # not executable
    wrapper = ("import multiprocessing, sys\n"
               f"multiprocessing.set_executable({str(interpreter)!r})\n"
               "from repro.cli import main\nsys.exit(main(sys.argv[1:]))\n")
    root = tmp_path / "runs"
    done = subprocess.run([sys.executable, "-c", wrapper, *argv, "--profile", str(QUICK),
                           "--root", str(root)], capture_output=True, text=True, timeout=120)
    assert done.returncode == 2
    refusal(done.stderr, interpreter, progress=True)
    assert not list(root.glob("*/*/*/seed=*"))


def test_a_study_reads_only_the_runs_its_config_made(tmp_path, capsys):
    """A profile file that takes the quick profile's name with other physics: its runs are not
    the quick profile's, in persistence and learning as in table1 (issue 35, item 2)."""
    other = tmp_path / "other.toml"
    other.write_text(f'extends = "{QUICK}"\nname = "quick"\n[physics]\nsteps = 180\n'
                     f'middle_step = 90\n')
    root = tmp_path / "runs"
    assert exit_code(["run", "--profile", str(other), "--condition", "single", "--seed", "0",
                      "--duration", "5", "--root", str(root)]) == 0
    capsys.readouterr()
    for study in ("persistence", "learning"):
        assert exit_code([study, str(root), "--profile", str(QUICK), "--duration", "5"]) == 2
        refused(capsys, Run.of(load_profile(other), "single", 0).place(root), "'quick'")
        assert exit_code([study, str(root), "--profile", str(other)]) == 2  # made at 5 s
        capsys.readouterr()
        assert exit_code([study, str(root), "--profile", str(other), "--duration", "5"]) == 0
        assert "| single | 1 |" in capsys.readouterr().out


def test_every_error_meant_for_the_user_has_one_root():
    from repro.cli.options import UsageError
    from repro.config import ConfigError
    from repro.errors import ReproError
    from repro.jobs import JobError
    from repro.live.answers import ReplayError
    from repro.store import StoreError

    for kind, base in ((ConfigError, ValueError), (StoreError, RuntimeError),
                       (JobError, RuntimeError), (ReplayError, ValueError),
                       (UsageError, Exception)):
        assert issubclass(kind, ReproError) and issubclass(kind, base)


@pytest.mark.parametrize("argv", [
    ["run", "--condition", "single", "--seed", "0"],
    ["table1", "--runs", "1", "--conditions", "single"],
])
def test_a_profile_file_may_not_make_runs_under_a_built_in_name(argv, tmp_path, capsys):
    """Its runs would pass for the built-in's (issue 35, item 3); `--set name=code` was
    refused already, a file saying `name = "code"` was not."""
    borrowed = tmp_path / "borrowed.toml"
    borrowed.write_text('extends = "code"\nname = "code"\n[run]\nsuccess_window = 10\n')
    root = tmp_path / "runs"
    assert exit_code([*argv, "--profile", str(borrowed), "--root", str(root)]) == 2
    refused(capsys, borrowed, "'code'")
    assert not root.exists() or not list(root.rglob("seed=*"))


def test_a_profile_file_under_a_built_in_name_still_reads_what_its_runs_left(tmp_path, capsys):
    """docs/paper-libm.toml: the paper's name, libm arithmetic, its 90 runs in results/libm."""
    top = TOP
    assert exit_code(["table1", "--profile", str(top / "docs" / "paper-libm.toml"), "--runs",
                      "30", "--results", str(top / "results" / "libm"), "--root",
                      str(tmp_path / "runs"), "--out", str(tmp_path / "t")]) == 0
    assert "| single | ours | 0/30 |" in capsys.readouterr().out


def test_a_resource_tracker_killed_mid_batch_costs_one_note_not_tracebacks():
    """Its relaunch once printed a KeyError traceback per semaphore (issue 35, item 6)."""
    import subprocess

    code = ("import os, signal, time\n"
            "from multiprocessing import resource_tracker\n"
            "from repro.pool import Pool\n"
            "with Pool(2) as pool:\n    print(pool.submit(abs, -1).result())\n"
            "os.kill(resource_tracker._resource_tracker._pid, signal.SIGKILL)\n"
            "time.sleep(0.5)\n"
            "with Pool(2) as pool:\n    print(pool.submit(abs, -2).result())\n")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120)
    assert (done.returncode, done.stdout.split()) == (0, ["1", "2"])
    assert done.stderr.strip() == ("note: multiprocessing's resource tracker had died; a new "
                                   "one took its place")


def test_a_root_with_spaces_a_newline_and_non_ascii_runs_and_replays(tmp_path, capsys):
    """A round of our own (issue 34): odd but legal paths hold."""
    root = tmp_path / "sp ace" / "ü\nnl"
    assert exit_code(["run", "--profile", str(QUICK), "--condition", "single", "--seed", "0",
                      "--duration", "5", "--root", str(root)]) == 0
    run = next(root.glob("quick/cadence=10/single/seed=0000"))
    capsys.readouterr()
    assert exit_code(["replay", str(run)]) == 0
    assert capsys.readouterr().out.strip() == "identical"


@pytest.mark.slow
def test_a_temporary_directory_that_is_not_there_is_no_bar(tmp_path):
    """TMPDIR naming no directory (a round of our own, issue 34): Python's tempfile falls back,
    and a batch with workers still runs."""
    import os
    import subprocess

    done = subprocess.run([sys.executable, "-m", "repro", "table1", "--profile", str(QUICK),
                           "--runs", "1", "--conditions", "single", "--workers", "2", "--root",
                           str(tmp_path / "runs")], capture_output=True, text=True,
                          env={**os.environ, "TMPDIR": str(tmp_path / "nothere")}, timeout=300)
    assert done.returncode == 0, done.stderr
    assert "| single | ours | " in done.stdout
