import argparse
import signal
import subprocess
import sys
import time

from command_line import exit_code, refused
from testdata import QUICK, TOP

from repro import store
from repro.cli import build_parser
from repro.experiment import Cell, Run
from repro.provenance import recorded


def _commands():
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return sub.choices


def test_every_command_with_a_shown_profile_takes_set():
    for name, command in _commands().items():
        options = {o: a for a in command._actions for o in a.option_strings}
        if "--profile" in options and options["--profile"].help != argparse.SUPPRESS:
            assert "--set" in options, name


def test_help_lists_every_command_and_each_command_has_its_own(capsys):
    assert exit_code(["--help"]) == 0
    listed = capsys.readouterr().out
    for name in _commands():
        assert f"    {name}" in listed, name
        assert exit_code([name, "--help"]) == 0
        assert capsys.readouterr().out.startswith(f"usage: repro {name}")


def test_the_command_line_is_built_without_the_physics_or_scipy():
    code = ("import sys; from repro.cli import build_parser; build_parser(); "
            "print(sorted({'pybullet', 'scipy', 'numba'} & sys.modules.keys()))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert out.strip() == "[]"


def test_set_changes_the_profile_and_a_new_name_keeps_the_runs_apart(tmp_path, capsys):
    argv = ["run", "--profile", str(QUICK), "--condition", "single", "--seed", "0",
            "--root", str(tmp_path), "--set", "name=quick_short,run.duration_s=30"]
    assert exit_code(argv) == 0
    path = Run(Cell("quick_short", 10.0), "single", 0).place(tmp_path)
    _, config, run = recorded(path)
    assert (config.name, config.run.duration_s, run.index) == ("quick_short", 30.0, 0)
    assert store.read_summary(path)["profile"] == "quick_short"
    capsys.readouterr()  # the run's progress
    assert exit_code(["run", "--profile", str(QUICK), "--condition", "single", "--seed", "0",
                      "--root", str(tmp_path), "--set", "physics.nope=1"]) == 2
    refused(capsys, "'physics.nope'")


def _started_run(root, condition: str, duration: str) -> subprocess.Popen:
    """A ``repro run`` of seed 0 in a child process, once it says it has started."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "repro", "run", "--profile", str(QUICK), "--condition",
         condition, "--seed", "0", "--root", str(root), "--duration", duration],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    line = proc.stderr.readline()  # "running ...": the run has started
    assert line.startswith(f"running {condition} seed 0"), line
    return proc


def test_a_stopped_run_says_it_was_not_written(tmp_path):
    proc = _started_run(tmp_path, "allied", "3000")
    time.sleep(0.5)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 128 + signal.SIGTERM
    assert err.strip().splitlines()[-1] == (
        "repro: terminated (SIGTERM); the run was not written (a run is saved whole, at its "
        "end)")
    assert not store.is_complete(Run(Cell("quick", 10.0), "allied", 0).place(tmp_path))


def test_sigusr1_lets_a_lone_run_finish_and_saves_it_then_says_it_was_drained(tmp_path):
    proc = _started_run(tmp_path, "single", "60")
    proc.send_signal(signal.SIGUSR1)
    out, err = proc.communicate(timeout=120)
    path = Run(Cell("quick", 10.0), "single", 0).place(tmp_path)
    assert proc.returncode == 128 + signal.SIGUSR1, err
    assert store.is_complete(path) and out  # whole, and its summary printed
    assert err.strip().splitlines()[-1] == (
        f"repro: drained (SIGUSR1): the run in flight was finished; it is saved in {path}")


def test_a_sweep_is_of_the_studys_10_runs_a_point_and_table1_of_what_results_holds():
    """repro table1 and make table1 both take the 30 runs per condition results/ holds; the
    paper's 300 only when asked (it planned 810 runs, ~116 CPU-hours, by default)."""
    parser = build_parser()
    assert parser.parse_args(["sweep", "cadence", "--values", "15,30"]).default_runs == 10
    assert parser.parse_args(["table1"]).default_runs == 30
    makefile = (TOP / "Makefile").read_text()
    assert "RUNS    ?= 30\n" in makefile
