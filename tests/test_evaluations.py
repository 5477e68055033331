"""The evaluations of a generation spread over processes give the same bytes (issue: --jobs)."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from command_line import exit_code
from testdata import QUICK, TESTS

from repro import physics, pool, store
from repro.config import load_profile
from repro.evaluations import Evaluations
from repro.experiment import Run


def _files(root):
    return {str(f.relative_to(root)): f.read_bytes() for f in sorted(Path(root).rglob("*"))
            if f.is_file() and f.name != "timing.json"}


def test_spread_evaluations_are_bitwise_those_made_here(quick_config):
    weights = np.random.default_rng(5).uniform(-1, 1, size=(7, 44))
    alone = physics.evaluate_many(weights, quick_config.physics)
    for jobs in (1, 2, 3):
        with Evaluations(jobs) as evaluations:
            got = evaluations(weights, quick_config.physics)
            assert evaluations.cpu_s > 0
            # with workers, this process evaluates nothing: they do all of it
            assert evaluations.elsewhere_s == (evaluations.cpu_s if jobs > 1 else 0)
        assert len(got) == len(alone)
        for a, b in zip(alone, got, strict=True):
            assert np.array_equal(a.sensors, b.sensors) and np.array_equal(a.xy, b.xy)
            assert not b.sensors.flags.writeable and not b.xy.flags.writeable


def test_with_workers_this_process_never_compiles_the_physics_loop(quick_config):
    code = ("import sys, numpy as np; sys.path[:0] = sys.argv[1:]; "
            "from testdata import QUICK; from repro.config import load_profile; "
            "from repro.evaluations import Evaluations; from repro.physics import bullet; "
            "c = load_profile(QUICK).physics; "
            "e = Evaluations(2); e.__enter__(); e(np.zeros((3, 44)), c); e.__exit__(None); "
            "print(len(bullet._closed_loop.signatures))")
    import subprocess
    import sys

    here = str(TESTS)
    out = subprocess.run([sys.executable, "-c", code, here], capture_output=True, text=True,
                         check=True).stdout
    assert out.strip() == "0"


def test_jobs_must_be_positive():
    with pytest.raises(ValueError, match="jobs must be >= 1"):
        Evaluations(0)


@pytest.mark.parametrize("profile, duration", [(str(QUICK), None), ("paper", "40")])
@pytest.mark.slow
def test_a_run_is_the_same_bytes_with_1_2_or_3_jobs_and_replays_with_any(tmp_path, capsys,
                                                                       profile, duration):
    made = {}
    for jobs in ("1", "2", "3"):
        argv = ["run", "--profile", profile, "--condition", "allied", "--seed", "2", "--root",
                str(tmp_path / jobs), "--jobs", jobs]
        assert exit_code(argv + (["--duration", duration] if duration else [])) == 0
        made[jobs] = _files(tmp_path / jobs)
    assert made["1"] and made["1"] == made["2"] == made["3"]
    config = load_profile(profile)
    if duration:
        config = config.replace(**{"run.duration_s": float(duration)})
    path = Run.of(config, "allied", 2).place(tmp_path / "1")
    capsys.readouterr()
    assert exit_code(["replay", str(path), "--jobs", "2"]) == 0
    assert capsys.readouterr().out.strip().endswith("identical")


@pytest.mark.slow
def test_a_batch_with_fewer_runs_than_workers_spreads_them_the_same_bytes(tmp_path):
    argv = ["--profile", str(QUICK), "--condition", "single", "--seed", "0"]
    assert exit_code(["run", *argv, "--root", str(tmp_path / "alone"), "--jobs", "1"]) == 0
    assert exit_code(["table1", "--profile", str(QUICK), "--conditions", "single", "--runs",
                      "1", "--workers", "2", "--root", str(tmp_path / "batch")]) == 0
    alone = _files(tmp_path / "alone")
    batch = {k: v for k, v in _files(tmp_path / "batch").items() if k in alone}
    assert alone and batch == alone
    path = Run.of(load_profile(QUICK), "single", 0).place(tmp_path / "batch")
    assert store.read_timing(path)["jobs"] == 2  # the idle worker slot evaluated too


def test_the_probe_is_the_same_table_from_spread_evaluations(quick_config):
    from repro import probe

    rows = [("profile", "random", probe.random_weights(10, seed=1), quick_config.physics)]
    with Evaluations(2) as evaluations:
        spread = probe.table(rows, seed=3, folds=2, evaluations=evaluations)
    assert spread == probe.table(rows, seed=3, folds=2)


def test_a_worker_of_evaluations_imports_no_pyarrow_and_one_of_runs_keeps_pandas_out():
    loaded = "[m in __import__('sys').modules for m in ('pyarrow', 'pandas', 'numba')]"
    with Evaluations(2) as evaluations:
        evaluations(np.zeros((2, 44)), load_profile(QUICK).physics)
        assert evaluations._workers.submit(eval, loaded).result() == [False, False, True]
    with pool.Pool(1, initializer=store.keep_pandas_out) as runs:
        assert runs.submit(eval, loaded).result() == [True, False, False]


STOP_IN_SPAWN = '''
import os, signal, sys
from multiprocessing import popen_spawn_posix
from repro import pool

class Terminated(BaseException):
    pass

def on_term(*_):
    raise Terminated

launch = popen_spawn_posix.Popen._launch

def launch_then_stop(self, obj):
    launch(self, obj)
    os.kill(os.getpid(), signal.SIGTERM)  # after the spawn, before the pool has noted it

if __name__ == "__main__":
    signal.signal(signal.SIGTERM, on_term)
    popen_spawn_posix.Popen._launch = launch_then_stop
    try:
        with pool.Pool(1) as workers:
            workers.submit(abs, -1).result()
    except Terminated:
        print("terminated", file=sys.stderr)
'''


def test_a_stop_while_a_worker_is_spawned_leaves_no_worker_to_fail_after_it(tmp_path):
    script = tmp_path / "stop_in_spawn.py"
    script.write_text(STOP_IN_SPAWN)
    # stderr is read to its end: a worker left behind would write its traceback there
    done = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                          timeout=60)
    assert done.stderr == "terminated\n"


def test_a_handler_set_outside_python_is_left_in_place_while_a_worker_is_spawned(monkeypatch):
    monkeypatch.setattr(pool.signal, "getsignal", lambda signum: None)  # as signal's docs allow
    monkeypatch.setattr(pool.signal, "signal", lambda *a: pytest.fail("it replaced a handler"))
    with pool.Pool(1) as workers:
        assert workers.submit(abs, -1).result() == 1
