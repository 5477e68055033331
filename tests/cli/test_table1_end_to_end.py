"""`repro table1` over real (short) runs: resumable, and independent of the worker count."""

from pathlib import Path

import pytest
from command_line import exit_code, refused
from testdata import QUICK as QUICK_PATH
from testdata import TESTS, TOP

from repro.cli import main

QUICK = str(QUICK_PATH)


def _table1(root, workers):
    return main(["table1", "--profile", QUICK, "--root", str(root), "--runs", "2",
                 "--workers", str(workers)])


def _snapshot(root):
    """Every run file and table file under root, by relative path."""
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(Path(root).rglob("*"))
            if p.is_file() and p.name != "timing.json"}


@pytest.mark.slow
def test_table1_is_the_same_from_1_or_2_workers_and_resumes(tmp_path, capsys):
    one, two = tmp_path / "one", tmp_path / "two"
    assert _table1(one, 1) == 0
    printed = capsys.readouterr().out
    assert "| single | paper | 53/300" in printed and "| single | ours |" in printed
    assert _table1(two, 2) == 0
    first = _snapshot(one)
    assert len([k for k in first if k.endswith("summary.parquet")]) == 6
    assert first == _snapshot(two)
    # a run lost (as if killed before it was written): the rerun does only that one
    lost = next(Path(one).rglob("opposing/seed=0001"))
    for file in lost.iterdir():
        file.unlink()
    lost.rmdir()
    capsys.readouterr()
    assert _table1(one, 2) == 0
    err = capsys.readouterr().err
    assert "1 run" in err or "1/1" in err
    assert _snapshot(one) == first


def test_bad_batch_input_is_one_line_and_exit_2(capsys):
    for argv, named in ((["table1", "--runs", "0"], ["--runs", "0"]),
                        (["table1", "--conditions", "single,duo"], ["--conditions", "single,duo"]),
                        (["sweep", "cadence", "--values", "15,abc"], ["--values", "15,abc"]),
                        (["sweep", "cadence", "--values", "15,-3"], ["--values", "-3"])):
        assert exit_code(argv) == 2
        refused(capsys, *named)


@pytest.mark.slow
def test_a_corrupt_run_is_redone_and_a_foreign_one_refused(tmp_path, capsys):
    root = tmp_path / "runs"
    argv = ["table1", "--profile", QUICK, "--root", str(root), "--runs", "1",
            "--workers", "2"]
    assert main(argv) == 0
    before = _snapshot(root)
    broken = next(root.rglob("allied/seed=0000/models.parquet"))
    broken.write_bytes(b"garbage")
    capsys.readouterr()
    assert main(argv) == 0
    assert "redoing a corrupt run" in capsys.readouterr().err
    assert _snapshot(root) == before
    # a run of another configuration copied in among them is not counted
    other = tmp_path / "elsewhere"
    assert main(["run", "--profile", QUICK, "--root", str(other), "--condition", "single",
                 "--seed", "5", "--duration", "40"]) == 0
    source = next(other.rglob("seed=0005"))
    source.rename(next(root.rglob("single")) / "seed=0005")
    capsys.readouterr()
    assert main(argv) == 0  # beyond --runs 1: not counted, not in the way
    assert "| single | ours | " in capsys.readouterr().out
    assert main([*argv[:-3], "6", "--workers", "2"]) == 2
    refused(capsys, next(root.rglob("single")) / "seed=0005", progress=True)


def _pool_workers(pid):
    """The pids of the multiprocessing workers that ``pid`` started (from /proc)."""
    found = []
    for entry in Path("/proc").iterdir():
        try:
            stat = (entry / "stat").read_text()
            cmdline = (entry / "cmdline").read_bytes()
        except OSError:
            continue
        if int(stat.rpartition(")")[2].split()[1]) == pid and b"spawn_main" in cmdline:
            found.append(int(entry.name))
    return found


def _alive(pid):
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rpartition(")")[2].split()[0]
    except OSError:
        return False
    return state != "Z"


def test_sigterm_stops_the_pool_workers_and_says_so(tmp_path):
    import os
    import signal
    import subprocess
    import sys
    import time

    profile = tmp_path / "long.toml"  # runs long enough to be caught in flight
    profile.write_text(f'extends = "{QUICK}"\nname = "long"\n[run]\nduration_s = 3000.0\n')
    proc = subprocess.Popen(
        [sys.executable, "-m", "repro", "table1", "--profile", str(profile), "--root",
         str(tmp_path / "runs"), "--runs", "1", "--workers", "2"],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True)
    workers = []
    try:
        deadline = time.monotonic() + 120
        while len(workers) < 2:
            assert proc.poll() is None and time.monotonic() < deadline
            time.sleep(0.05)
            workers = _pool_workers(proc.pid)
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=60)
        assert proc.returncode == 128 + signal.SIGTERM
        assert err.decode().strip().splitlines()[-1] == (
            "repro: terminated (SIGTERM); complete runs are kept, rerun to resume")
        deadline = time.monotonic() + 30
        while any(_alive(pid) for pid in workers):
            assert time.monotonic() < deadline, "pool workers still running"
            time.sleep(0.05)
    finally:
        for pid in [proc.pid, *workers]:
            if _alive(pid):
                os.kill(pid, signal.SIGKILL)
        proc.wait()


@pytest.mark.slow
def test_sigusr1_drains_a_batch_its_runs_in_flight_finished_and_saved(tmp_path, capsys):
    import signal
    import subprocess
    import sys
    import time

    from repro import layout, store
    from repro.experiment import Cell

    root, results = tmp_path / "runs", tmp_path / "results"
    proc = subprocess.Popen(
        [sys.executable, "-m", "repro", "table1", "--profile", str(QUICK), "--root", str(root),
         "--results", str(results), "--new-results", "--runs", "3", "--workers", "2"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 300
        while not any(store.is_complete(p) for p in root.glob("*/*/*/seed=*")):
            assert proc.poll() is None and time.monotonic() < deadline
            time.sleep(0.05)
        proc.send_signal(signal.SIGUSR1)
        out, err = proc.communicate(timeout=300)
    finally:
        proc.kill()
    assert proc.returncode == 128 + signal.SIGUSR1 and out == ""  # no table: it is not whole
    made = sorted(p for p in root.glob("*/*/*/seed=*"))
    assert 2 <= len(made) < 9 and all(store.is_complete(p) for p in made)
    assert err.strip().splitlines()[-1] == (
        f"repro: drained (SIGUSR1): the runs in flight were finished, {len(made)} of the 9 to "
        f"do were made; complete runs are kept, rerun to resume")
    assert len(layout.result_files(results, Cell("quick", 10.0))) == len(made)
    assert main(["table1", "--profile", QUICK, "--root", str(root), "--results", str(results),
                 "--runs", "3", "--workers", "2"]) == 0
    assert f"{len(made)} of 9 runs are saved" in capsys.readouterr().err


@pytest.mark.slow
def test_saved_results_stand_in_for_runs_unless_the_profile_changed(tmp_path, capsys):
    results = tmp_path / "results"
    argv = ["table1", "--profile", QUICK, "--runs", "1", "--workers", "2",
            "--results", str(results), "--new-results"]
    assert main([*argv, "--root", str(tmp_path / "first")]) == 0
    table = capsys.readouterr().out
    saved = {p: p.read_bytes() for p in sorted(results.rglob("seed=*.parquet"))}
    assert len(saved) == 3
    assert main([*argv, "--root", str(tmp_path / "second")]) == 0  # nothing to run
    assert capsys.readouterr().out == table
    assert not (tmp_path / "second").exists() or not any((tmp_path / "second").rglob("*.parquet"))
    changed = tmp_path / "quick.toml"  # the same name, another learning rate
    changed.write_text(f'extends = "{QUICK}"\nname = "quick"\n[models]\nlearning_rate = 0.2\n')
    argv[2] = str(changed)
    assert exit_code([*argv, "--root", str(tmp_path / "third")]) == 2
    refused(capsys, "3 saved results", "quick", results)
    assert {p: p.read_bytes() for p in sorted(results.rglob("seed=*.parquet"))} == saved


def test_kill_9_of_a_batch_leaves_no_worker_behind(tmp_path):
    import os
    import signal
    import subprocess
    import sys
    import time

    script = (
        "import sys; from repro import jobs; from repro.config import load_profile; "
        "from repro.experiment import CONDITIONS; import synthetic\n"
        "config = load_profile('paper').replace(name='synthetic')\n"
        "tasks = jobs.plan(root=sys.argv[1], config=config, conditions=CONDITIONS, runs=20)\n"
        "jobs.run_tasks(tasks, root=sys.argv[1], config=config, workers=2, progress=False, "
        "compute=synthetic.compute_slow)\n")
    env = {**os.environ, "PYTHONPATH": str(TESTS)}
    proc = subprocess.Popen([sys.executable, "-c", script, str(tmp_path)], env=env,
                            start_new_session=True, stderr=subprocess.DEVNULL)
    workers = []
    try:
        deadline = time.monotonic() + 60
        while len(workers) < 2 or not list(tmp_path.rglob("summary.parquet")):
            assert proc.poll() is None and time.monotonic() < deadline
            time.sleep(0.05)
            workers = _pool_workers(proc.pid)
        os.kill(proc.pid, signal.SIGKILL)  # the batch alone, not its process group
        proc.wait()
        deadline = time.monotonic() + 20
        while any(_alive(pid) for pid in workers):
            assert time.monotonic() < deadline, "a worker outlived its batch"
            time.sleep(0.05)
    finally:
        for pid in workers:
            if _alive(pid):
                os.kill(pid, signal.SIGKILL)


@pytest.mark.slow
def test_a_sweep_saves_its_runs_and_rebuilds_from_results_alone(tmp_path, capsys):
    results = tmp_path / "results"
    argv = ["sweep", "cadence", "--values", "5,10", "--profile", QUICK, "--runs", "1",
            "--conditions", "single", "--workers", "2", "--results", str(results),
            "--new-results"]
    assert main([*argv, "--root", str(tmp_path / "runs")]) == 0
    sweep = results / "quick"
    made = {name: (sweep / name).read_bytes() for name in ("sweep.md", "sweep.csv", "sweep.png")}
    assert "## single" in made["sweep.md"].decode() and "allied" not in made["sweep.md"].decode()
    saved = sorted(p.relative_to(results) for p in results.rglob("seed=*.parquet"))
    assert [str(p) for p in saved] == ["quick/cadence=10/single/seed=0000.parquet",
                                       "quick/cadence=5/single/seed=0000.parquet"]
    capsys.readouterr()
    assert main([*argv, "--root", str(tmp_path / "fresh")]) == 0  # a fresh clone: no runs
    assert "2 of 2 runs are saved" in capsys.readouterr().err
    assert not (tmp_path / "fresh" / "quick").exists()
    assert {name: (sweep / name).read_bytes() for name in made} == made
    smaller = [*argv[:3], "5", *argv[4:], "--root", str(tmp_path / "fresh")]  # one cadence
    assert main(smaller) == 0
    assert "leaves out, so its sweep there stays" in capsys.readouterr().err
    assert {name: (sweep / name).read_bytes() for name in made} == made
    assert "| 5 s |" in (tmp_path / "fresh" / "quick" / "sweep.md").read_text()
    fuller = [*argv[:9], "single,allied", *argv[10:], "--root", str(tmp_path / "fresh")]
    assert main(fuller) == 0  # shows every point of the saved sweep, and more: replaces it
    assert "note:" not in capsys.readouterr().err
    assert "## allied" in (sweep / "sweep.md").read_text()


@pytest.mark.slow
def test_a_sweep_shows_the_runs_asked_for_and_leaves_a_fuller_one_saved(tmp_path, capsys):
    results = tmp_path / "results"
    argv = ["sweep", "cadence", "--values", "5", "--profile", QUICK, "--conditions", "single",
            "--workers", "1", "--results", str(results), "--root", str(tmp_path / "runs"),
            "--new-results"]
    assert main([*argv, "--runs", "2"]) == 0
    saved = (results / "quick" / "sweep.md").read_bytes()
    assert "| runs | 2 |" in saved.decode()
    capsys.readouterr()
    assert main([*argv, "--runs", "1"]) == 0
    assert "leaves out, so its sweep there stays" in capsys.readouterr().err
    assert (results / "quick" / "sweep.md").read_bytes() == saved
    assert "| runs | 1 |" in (tmp_path / "runs" / "quick" / "sweep.md").read_text()


@pytest.mark.slow
def test_saved_only_shows_a_partial_sweep_and_makes_no_run(tmp_path, capsys):
    results = tmp_path / "results"
    argv = ["sweep", "cadence", "--values", "5,10", "--profile", QUICK, "--conditions", "single",
            "--results", str(results), "--new-results"]
    assert main([*argv[:3], "5", *argv[4:], "--runs", "1", "--workers", "1",
                 "--root", str(tmp_path / "runs")]) == 0
    capsys.readouterr()
    runs = _snapshot(tmp_path / "runs")
    assert main([*argv, "--runs", "2", "--saved-only", "--root", str(tmp_path / "runs")]) == 0
    err = capsys.readouterr().err
    assert err.splitlines()[-1] == ("--saved-only: 3 of 4 runs are still to make; made none, "
                                    "showed what is saved")
    assert "note: no run at 10 s yet: left out" in err
    assert _snapshot(tmp_path / "runs") == runs  # no run made, nothing there rewritten
    assert len(list(results.rglob("seed=*.parquet"))) == 1
    with open(results / "quick" / "sweep.csv") as file:
        shown = file.read()
    assert "\n5,single,answers,1,1," in shown and "\n10," not in shown  # 10 s: no run to show


@pytest.mark.parametrize("profile", ["paper", "oracle"])
def test_docs_cadence_shows_the_committed_sweep_as_it_is(profile):
    top = TOP
    sweep = (top / "results" / profile / "sweep.md").read_text()
    tables = sweep.split("\n", 2)[2].strip().replace("## ", "#### ")  # under its profile
    assert tables in (top / "docs" / "cadence.md").read_text()


COMMITTED_TABLES = {"paper": 30, "code_pose": 30, "code_graded_oracle": 30,  # runs a condition
                    "code_light_at_goal": 30, "code_light_at_goal_graded_oracle": 10,
                    "code_light_at_goal_pose": 30}
CADENCES = ["cadence", "--values", "15,30,60,120,240", "--conditions", "single,allied"]
COMMITTED_SWEEPS = {  # where each sweep is committed under results/: its arguments
    "paper": [*CADENCES, "--runs", "10", "--profile", "paper"],
    "oracle": [*CADENCES, "--runs", "10", "--profile", "oracle"],
    "code_pose/sweep-users": ["users", "--values", "2,4,8", "--conditions", "allied",
                              "--runs", "10", "--profile", "code_pose"],
    "code_pose-crowd4/sweep-opposing_users": [
        "opposing_users", "--values", "0,1,2", "--conditions", "opposing", "--set",
        "clients.users=4,name=code_pose-crowd4", "--runs", "10", "--profile", "code_pose"],
    "code_pose": [*CADENCES, "--runs", "10", "--profile", "code_pose"],
    "code_pose/sweep-epsilon": ["epsilon", "--values", "0,0.1,0.2,0.3", "--conditions",
                                "single,allied", "--runs", "10", "--profile", "code_pose"],
    "code_pose/sweep-cv": ["cv", "--values", "0,0.5,1", "--conditions", "single,allied",
                           "--runs", "10", "--profile", "code_pose"],
}


@pytest.mark.slow
def test_the_committed_table1_and_sweeps_are_what_results_rebuild(tmp_path, capsys):
    results = TOP / "results"
    common = ["--saved-only", "--results", str(results), "--root", str(tmp_path / "runs")]
    made = {}
    for profile, runs in COMMITTED_TABLES.items():
        made[profile] = (tmp_path / profile, results / profile / "cadence=60")
        assert exit_code(["table1", "--profile", profile, "--runs", str(runs), *common,
                          "--out", str(made[profile][0])]) == 0
    for place, sweep in COMMITTED_SWEEPS.items():
        made[place] = (tmp_path / "sweeps" / place, results / place)
        assert exit_code(["sweep", *sweep, *common, "--out", str(made[place][0])]) == 0
    capsys.readouterr()
    for again, committed in made.values():
        for name in sorted(p.name for p in again.iterdir() if p.suffix in (".md", ".csv")):
            assert (again / name).read_text() == (committed / name).read_text(), name


@pytest.mark.parametrize("profile", ["paper", "code"])
def test_docs_calibration_gives_the_generations_the_committed_table_shows(profile):
    import re

    top = TOP
    table = (top / "results" / profile / "cadence=60" / "table1.md").read_text()
    gens = {c: re.search(rf"\| {c} \| ours \| [^|]+\| [^|]+\| (\d+) ±", table)[1]
            for c in ("single", "allied", "opposing")}
    said = " ".join((top / "docs" / "calibration.md").read_text().split())
    assert (f"single {gens['single']}, allied {gens['allied']}, opposing {gens['opposing']} "
            f"generations per run") in said


def test_a_batch_into_a_committed_study_makes_no_run_unless_its_size_is_named(tmp_path, capsys):
    results = tmp_path / "results"
    common = ["table1", "--profile", QUICK, "--workers", "1", "--results", str(results),
              "--new-results"]
    assert main([*common, "--runs", "1", "--conditions", "single",
                 "--root", str(tmp_path / "runs")]) == 0
    saved = sorted(results.rglob("*"))
    capsys.readouterr()
    assert main([*common, "--root", str(tmp_path / "fresh")]) == 2  # 30 a condition by default
    refused(capsys, "89 of the 90", results, "--runs", "--conditions", "--saved-only")
    assert sorted(results.rglob("*")) == saved and not (tmp_path / "fresh" / "quick").exists()
