import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import synthetic
from command_line import naming
from testdata import TESTS

from repro import drains, jobs, layout, store
from repro.config import load_profile
from repro.experiment import CONDITIONS, Cell, Run
from repro.stats import write_table1

CONFIG = load_profile("paper").replace(name="synthetic")
RULE = "final_each_generation"
RUNS = 6


def _plan(root, runs=RUNS):
    return jobs.plan(root=root, config=CONFIG, conditions=CONDITIONS, runs=runs)


def _run(root, compute=synthetic.compute, workers=2, **kwargs):
    return jobs.run_tasks(_plan(root), root=root, config=CONFIG, workers=workers,
                          compute=compute, progress=False, **kwargs)


def _outputs(root):
    """Every Parquet file of the runs and the Table 1 files, by relative path."""
    write_table1(root, Cell("synthetic", 60.0), success_rule=RULE, out_dir=root)
    files = sorted(Path(root).rglob("*.parquet")) + [
        Path(root) / n for n in ("table1.md", "table1.csv", "table1.png")]
    return {str(f.relative_to(root)): f.read_bytes() for f in files}


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    root = tmp_path_factory.mktemp("reference")
    report = _run(root, workers=1)
    assert report == jobs.JobReport(total=3 * RUNS, skipped=0, ran=3 * RUNS, redone=0)
    return _outputs(root)


def test_plan_lists_conditions_then_indices(tmp_path):
    tasks = jobs.plan(root=tmp_path, config=CONFIG, conditions=["allied", "single"], runs=2)
    assert [(t.condition, t.index) for t in tasks] == [
        ("allied", 0), ("allied", 1), ("single", 0), ("single", 1)]
    assert tasks[0] == Run(Cell("synthetic", 60.0), "allied", 0)
    assert tasks[0].place(tmp_path) == tmp_path / "synthetic/cadence=60/allied/seed=0000"
    sweep = jobs.plan_sweep(root=tmp_path, config=CONFIG, conditions=["single"], runs=2,
                            cadence_values=[30, 7.5, 30])
    assert [(t.cadence_s, t.index) for t in sweep] == [(30.0, 0), (30.0, 1), (7.5, 0), (7.5, 1)]
    assert jobs.task_config(CONFIG, sweep[2]).clients.cadence_s == 7.5
    with pytest.raises(jobs.JobError, match=naming("both")):
        jobs.plan(root=tmp_path, config=CONFIG, conditions=["both"], runs=2)
    (tmp_path / "file").write_text("")
    with pytest.raises(jobs.JobError, match=naming(tmp_path / "file")):
        jobs.plan(root=tmp_path / "file", config=CONFIG, conditions=["single"], runs=2)


def test_two_workers_give_the_bytes_of_one(tmp_path, reference, capsys):
    assert _run(tmp_path).ran == 3 * RUNS
    assert "rough, from a physics probe" in capsys.readouterr().err
    assert _outputs(tmp_path) == reference
    assert _run(tmp_path) == jobs.JobReport(total=18, skipped=18, ran=0, redone=0)
    assert "already complete" in capsys.readouterr().err


def test_a_failing_task_is_reported_and_a_rerun_does_only_the_missing(tmp_path, reference,
                                                                      capsys):
    with pytest.raises(jobs.JobError, match=naming("3 of 18", "synthetic failure")):
        _run(tmp_path, compute=synthetic.compute_failing_on_3)
    assert len(layout.run_dirs(tmp_path, Cell("synthetic", 60.0))) == 15
    capsys.readouterr()
    assert _run(tmp_path) == jobs.JobReport(total=18, skipped=15, ran=3, redone=0)
    assert ("3 runs to do at ~1.5 CPU-s each (by condition, from 15 done, timed on the machine "
            "that made them): ~00:04 of CPU time, ~00:02 on 2 worker slots"
            ) in capsys.readouterr().err
    assert _outputs(tmp_path) == reference


def test_the_estimate_measures_the_runs_of_tasks_saved_elsewhere_too(tmp_path, capsys):
    _run(tmp_path, workers=1)
    capsys.readouterr()
    planned = _plan(tmp_path, runs=RUNS + 1)
    new = [t for t in planned if t.index == RUNS]  # the others' summaries count as saved
    jobs.run_tasks(new, root=tmp_path, config=CONFIG, workers=1, compute=synthetic.compute,
                   progress=False, measured=planned)
    assert ("3 runs to do at ~1.5 CPU-s each (by condition, from 18 done, timed on the machine "
            "that made them)" in capsys.readouterr().err)


def test_progress_in_a_log_is_a_line_per_run_not_a_redrawn_bar(tmp_path, capsys):
    jobs.run_tasks(_plan(tmp_path)[:3], root=tmp_path, config=CONFIG, workers=1,
                   compute=synthetic.compute, progress=True)
    err = capsys.readouterr().err
    assert "\r" not in err
    done = [line.split(",")[0] for line in err.splitlines() if "runs done" in line]
    assert done == ["1/3 runs done", "2/3 runs done", "3/3 runs done"]


def test_each_complete_run_is_handed_on_as_it_finishes(tmp_path):
    seen = []

    def on_done(task):  # the run is already complete on disk when we hear of it
        assert store.is_complete(task.place(tmp_path))
        seen.append(task)

    with pytest.raises(jobs.JobError):
        _run(tmp_path, compute=synthetic.compute_failing_on_3, on_done=on_done)
    assert len(seen) == len(set(seen)) == 15
    assert set(seen) == {t for t in _plan(tmp_path)
                         if store.is_complete(t.place(tmp_path))}


def test_a_stopped_batch_leaves_no_lock_files(tmp_path):
    def stop(task):  # Ctrl-C as the first run completes, the workers busy with the next
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        _run(tmp_path, compute=synthetic.compute_slow, on_done=stop)
    assert not list(tmp_path.rglob(".lock-*"))
    assert sum(store.is_complete(t.place(tmp_path)) for t in _plan(tmp_path)) >= 1


def test_a_drained_batch_finishes_its_runs_in_flight_and_starts_no_other(tmp_path,
                                                                          reference):
    def drain(task):  # SIGUSR1 as the first run completes, the other worker busy
        if not drained:
            drained.append(task)
            os.kill(os.getpid(), signal.SIGUSR1)

    drained = []
    with pytest.raises(jobs.Drained, match=r"drained \(SIGUSR1\).* of the 18 to do were made"):
        _run(tmp_path, compute=synthetic.compute_slow, on_done=drain)
    assert signal.getsignal(signal.SIGUSR1) is signal.SIG_DFL  # given back
    places = [t.place(tmp_path) for t in _plan(tmp_path)]
    made = [p for p in places if p.exists()]
    assert 2 <= len(made) <= 4  # the first, the one in flight and at most one handed out meanwhile
    assert all(store.is_complete(p) for p in made) and not list(tmp_path.rglob(".lock-*"))
    assert _run(tmp_path).ran == 18 - len(made)
    assert _outputs(tmp_path) == reference


def test_a_drain_asked_before_the_batch_starts_no_run(tmp_path):
    with drains.taking_usr1():  # as the command line holds it while a batch plans
        os.kill(os.getpid(), signal.SIGUSR1)
        with pytest.raises(jobs.Drained, match=r"drained \(SIGUSR1\).* 0 of the 18 to do"):
            _run(tmp_path)
        assert signal.getsignal(signal.SIGUSR1) is drains.ask  # given back to the command
    assert signal.getsignal(signal.SIGUSR1) is signal.SIG_DFL
    assert not list(tmp_path.rglob("seed=*"))
    assert _run(tmp_path).ran == 18  # a new command starts undrained


def test_clear_claim_leaves_a_lock_that_is_held(tmp_path):
    path = tmp_path / "seed=0000"
    with store.claim(path):
        store.clear_claim(path)
        assert (tmp_path / ".lock-seed=0000").exists()
    assert not (tmp_path / ".lock-seed=0000").exists()


def test_a_worker_killed_once_costs_its_run_one_redo(tmp_path, reference, monkeypatch,
                                                     capsys):
    marks = tmp_path / "marks"
    marks.mkdir()
    monkeypatch.setenv("SYNTHETIC_MARKS", str(marks))
    root = tmp_path / "runs"
    assert _run(root, compute=synthetic.compute_dying_once_on_3).ran == 18
    assert len(list(marks.iterdir())) == 3  # three workers were killed, one per condition
    assert capsys.readouterr().err.count("a worker died computing") == 3
    assert _outputs(root) == reference


def test_a_run_whose_worker_dies_twice_fails_alone(tmp_path, reference):
    with pytest.raises(jobs.JobError, match=naming("3 of 18", "WorkerDied")):
        _run(tmp_path, compute=synthetic.compute_dying_on_3)
    done = {p.parent.name + p.name for p in
            layout.run_dirs(tmp_path, Cell("synthetic", 60.0))}
    assert done == {f"{c}seed={i:04d}" for c in CONDITIONS for i in range(RUNS) if i != 3}
    assert _run(tmp_path).ran == 3
    assert _outputs(tmp_path) == reference


def test_kill_9_of_the_whole_batch_then_resume(tmp_path, reference):
    script = (
        "import sys; from repro import jobs; from repro.config import load_profile; "
        "from repro.experiment import CONDITIONS; import synthetic\n"
        "config = load_profile('paper').replace(name='synthetic')\n"
        f"tasks = jobs.plan(root=sys.argv[1], config=config, conditions=CONDITIONS, runs={RUNS})\n"
        "jobs.run_tasks(tasks, root=sys.argv[1], config=config, workers=2, progress=False, "
        "compute=synthetic.compute_slow)\n")
    env = {**os.environ, "PYTHONPATH": str(TESTS)}
    proc = subprocess.Popen([sys.executable, "-c", script, str(tmp_path)], env=env,
                            start_new_session=True, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 30
    while len(layout.run_dirs(tmp_path, Cell("synthetic", 60.0))) < 4:
        assert proc.poll() is None and time.monotonic() < deadline
        time.sleep(0.02)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    done = len(layout.run_dirs(tmp_path, Cell("synthetic", 60.0)))
    assert 4 <= done < 18
    # a writer killed mid-write leaves a hidden temp dir; it is ignored
    place = Run(Cell("synthetic", 60.0), "opposing", 5).place(tmp_path)
    leftover = place.parent / ".tmp-seed=0005-killed"
    leftover.mkdir(parents=True, exist_ok=True)
    (leftover / "summary.parquet").write_bytes(b"PAR1 half")
    assert _run(tmp_path).ran == 18 - done
    assert not leftover.exists()
    assert _outputs(tmp_path) == reference


def test_a_corrupt_run_is_redone(tmp_path, reference, capsys):
    _run(tmp_path)
    path = Run(Cell("synthetic", 60.0), "single", 2).place(tmp_path)
    (path / "preferences.parquet").write_bytes(b"garbage")
    capsys.readouterr()
    assert _run(tmp_path) == jobs.JobReport(total=18, skipped=17, ran=1, redone=1)
    assert f"redoing a corrupt run: {path / 'preferences.parquet'}" in capsys.readouterr().err
    assert _outputs(tmp_path) == reference


def test_runs_of_another_config_are_kept_unless_forced(tmp_path, reference):
    other = CONFIG.replace(**{"run.success_window": 7})
    tasks = jobs.plan(root=tmp_path, config=other, conditions=["single"], runs=2)
    jobs.run_tasks(tasks, root=tmp_path, config=other, workers=1, progress=False,
                   compute=synthetic.compute)
    with pytest.raises(jobs.JobError,
                       match=naming("2 complete runs", tasks[0].place(tmp_path),
                                    "--force")):
        _run(tmp_path)
    assert _run(tmp_path, force=True).ran == 18
    assert _outputs(tmp_path) == reference


def test_dask_cluster_by_address_and_scheduler_file(tmp_path, reference):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        with pytest.raises(jobs.JobError, match=naming("3 of 18")):
            _run(tmp_path, compute=synthetic.compute_failing_on_3,
                 dask_address=cluster.scheduler_address)
        # Client.write_scheduler_file fails on this distributed version (tuple keys in metrics)
        (tmp_path / "scheduler.json").write_text(json.dumps(
            {"address": cluster.scheduler_address}))
        report = _run(tmp_path, dask_address=str(tmp_path / "scheduler.json"))
    assert report == jobs.JobReport(total=18, skipped=15, ran=3, redone=0)
    (tmp_path / "scheduler.json").unlink()
    assert _outputs(tmp_path) == reference


def test_a_second_writer_finding_the_run_complete_leaves_it(tmp_path):
    task = _plan(tmp_path)[0]
    kwargs = dict(root=tmp_path, config=CONFIG, force=False, compute=synthetic.compute)
    assert jobs.execute(task, **kwargs) is True
    before = (task.place(tmp_path) / "summary.parquet").stat().st_mtime_ns
    assert jobs.execute(task, **kwargs) is False
    assert (task.place(tmp_path) / "summary.parquet").stat().st_mtime_ns == before
    assert store.read_timing(task.place(tmp_path))["cpu_s"] == 1.5


def test_bad_executor_settings(tmp_path):
    with pytest.raises(jobs.JobError, match=naming("workers", "0")):
        _run(tmp_path, workers=0)
    with pytest.raises(jobs.JobError, match=naming(tmp_path / "no-such-scheduler.json")):
        _run(tmp_path, dask_address=str(tmp_path / "no-such-scheduler.json"))


def _must_not_compute(config, task):
    raise AssertionError(f"computed {task}")


def test_a_run_claimed_by_another_writer_is_passed_over(tmp_path):
    task = _plan(tmp_path)[0]
    kwargs = dict(root=tmp_path, config=CONFIG, force=False, compute=_must_not_compute)
    with store.claim(task.place(tmp_path)):
        with pytest.raises(store.RunBusyError, match=naming(task.place(tmp_path))):
            jobs.execute(task, wait=False, **kwargs)
    assert not task.place(tmp_path).exists()


def test_a_second_batch_leaves_the_runs_the_first_is_computing(tmp_path, reference):
    """The test holds one run's claim as another batch would, and writes that run itself."""
    import threading

    held = _plan(tmp_path)[4]
    reports = []
    with store.claim(held.place(tmp_path)):
        batch = threading.Thread(target=lambda: reports.append(_run(tmp_path)))
        batch.start()
        deadline = time.monotonic() + 60
        while len(layout.run_dirs(tmp_path, Cell("synthetic", 60.0))) < 17:
            assert batch.is_alive() and time.monotonic() < deadline
            time.sleep(0.02)
        tables, provenance, _ = synthetic.compute(CONFIG, held)
        store.write_run(held.place(tmp_path), tables, provenance=provenance,
                        timing={"cpu_s": 99.0})
    batch.join(timeout=60)
    assert reports == [jobs.JobReport(total=18, skipped=1, ran=17, redone=0)]
    assert store.read_timing(held.place(tmp_path)) == {"cpu_s": 99.0}
    assert _outputs(tmp_path) == reference


def test_a_run_with_a_flipped_provenance_is_redone(tmp_path, reference, capsys):
    import base64

    import pyarrow.parquet as pq

    _run(tmp_path)
    file = Run(Cell("synthetic", 60.0), "allied", 1).place(tmp_path) / "summary.parquet"
    data = file.read_bytes()
    blob = pq.ParquetFile(file).metadata.metadata[b"ARROW:schema"]
    raw = base64.b64decode(blob).replace(b'"cadence_s":60.0', b'"cadence_s":61.0')
    file.write_bytes(data.replace(blob, base64.b64encode(raw)))
    capsys.readouterr()
    assert _run(tmp_path) == jobs.JobReport(total=18, skipped=17, ran=1, redone=1)
    assert f"redoing a corrupt run: {file} fails its integrity check" in capsys.readouterr().err
    assert _outputs(tmp_path) == reference


def test_plan_bounds_the_number_of_runs(tmp_path):
    with pytest.raises(jobs.JobError, match=naming("100000000000")):
        jobs.plan(root=tmp_path, config=CONFIG, conditions=["single"], runs=100_000_000_000)
    with pytest.raises(jobs.JobError, match=naming("3000000", "2 cadences", "2 conditions",
                                                   "1000000 runs")):
        jobs.plan_sweep(root=tmp_path, config=CONFIG, conditions=["single", "allied"],
                        runs=1_000_000, cadence_values=[15, 30])  # 4000000 tasks: not listed


def test_a_failed_run_is_counted_as_failed_never_as_done(tmp_path, capsys):
    tasks = [t for t in _plan(tmp_path) if t.index in (2, 3)][:2]  # index 3 fails
    with pytest.raises(jobs.JobError, match=naming("1 of 2")):
        jobs.run_tasks(tasks, root=tmp_path, config=CONFIG, workers=1,
                       compute=synthetic.compute_failing_on_3, progress=True)
    lines = [line.split(", ") for line in capsys.readouterr().err.splitlines()
             if "runs done" in line]
    assert [parts[0] for parts in lines] == ["1/2 runs done", "1/2 runs done"]
    assert [parts[1] == "1 failed" for parts in lines] == [False, True]
