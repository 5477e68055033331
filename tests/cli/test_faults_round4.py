"""Bad input and faults, round four (issue 54): benchmarks that check nothing or leave orphans,
learning curves that trace back, lost stops, workers that never start. Each case gets a correct
result, or one line and exit status 2."""

import contextlib
import signal
import subprocess
import sys
import time

import pytest
from command_line import naming
from testdata import QUICK, TOP

from benchmarks import determinism
from repro.config import load_profile
from repro.experiment import Run

CHECK = "python -m benchmarks.determinism: error: "


@pytest.mark.parametrize(("argv", "named"), [
    (["--seeds", "5-2"], "5-2"), (["--seeds", "abc"], "abc"), (["--seeds", "3,3"], "3,3"),
    (["--seeds", "-1"], "-1"), (["--seeds", "0-99999999"], "0-99999999"),
    (["--jobs", "0"], "0"), (["--jobs", "x"], "x"), (["--jobs", "1,,2"], "1,,2"),
    (["--conditions", "both"], "both"), (["--conditions", ""], "''"),
    (["--profile", "nosuch"], "nosuch"), (["--duration", "nan"], "nan"),
    (["--duration", "-5"], "-5"),
])
def test_a_determinism_check_that_would_check_nothing_is_one_line(argv, named, monkeypatch,
                                                                    capsys):
    monkeypatch.setattr(determinism, "check", lambda *a, **k: pytest.fail("a run was made"))
    with pytest.raises(SystemExit) as stop:
        determinism.main(["--no-busy", *argv])
    assert stop.value.code == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith(CHECK) and named in err[0], err


def test_a_failed_run_in_the_determinism_check_says_why(tmp_path):
    profile = tmp_path / "broken.toml"  # loads, but repro run refuses it (another's name)
    profile.write_text(f'extends = "{QUICK}"\nname = "paper"\n')
    problems = determinism.check(str(profile), "single", 0, [1], tmp_path / "runs", "5")
    assert len(problems) == 1 and "exit status 2" in problems[0], problems
    assert "repro: error: " in problems[0] and "[" not in problems[0], problems


def _descendants(pid: int) -> list:
    import psutil

    return psutil.Process(pid).children(recursive=True)


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGHUP])
@pytest.mark.slow
def test_the_determinism_check_stopped_leaves_no_process_behind(signum, tmp_path):
    import psutil

    check = subprocess.Popen(
        [sys.executable, "-m", "benchmarks.determinism", "--profile", str(QUICK), "--seeds",
         "0", "--conditions", "single", "--jobs", "1", "--duration", "100000", "--root",
         str(tmp_path / "runs")], cwd=TOP, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        text=True)
    children = []
    try:
        for _ in range(600):  # until the busy process and the run are both there
            children = _descendants(check.pid)
            if any(c.cmdline()[1:4] == ["-m", "repro", "run"] for c in children):
                break
            time.sleep(0.1)
        assert len(children) >= 2, children
        check.send_signal(signum)
        _, err = check.communicate(timeout=60)
        alive = [c for c in children if c.is_running() and c.status() != psutil.STATUS_ZOMBIE]
        assert not alive, [c.cmdline() for c in alive]
        assert check.returncode == 128 + signum, err
        assert err.strip().splitlines()[-1].startswith("determinism: stopped"), err
    finally:
        for c in children:
            with contextlib.suppress(psutil.Error):
                c.kill()
        check.kill()
        check.communicate()


def _populations(ranked):
    import numpy as np

    from repro import learnability

    ranked = np.array(ranked)
    ids = np.unique(ranked)
    return learnability.Populations(index=0, ranked=ranked, ids=ids,
                                    x_middle=ids.astype(float), seen={"paper": np.ones((
                                        len(ids), 6))})


def test_a_table_larger_than_the_population_takes_the_earlier_generations_fittest():
    from repro import learnability

    pops = _populations([[1, 2], [3, 1], [4, 3]])  # a population of 2, three generations
    assert learnability.table_ids(pops, 1, 2) == [1, 3]  # as it always was
    assert learnability.table_ids(pops, 2, 4) == [1, 3, 4, 2]  # 2: from generation 0
    assert learnability.table_ids(pops, 1, 4) is None  # only 3 controllers shown by then
    assert learnability.table_ids(pops, 0, 3) is None


def test_a_generation_without_a_table_of_that_size_is_left_out_of_the_curve():
    from repro import learnability

    pops = _populations([[1, 2], [3, 1], [4, 3]])
    config = load_profile(QUICK)
    means = learnability.run_means(pops, config, condition="single", sets=["paper"],
                                   sizes=[8], every=1)
    points = learnability.curve([means], sets=["paper"], sizes=[8])
    assert points[0].runs == 0
    assert learnability.markdown(points, sizes=[8]).splitlines()[-1] == "| paper | - |"


def test_the_populations_kept_are_named_by_their_feature_sets(tmp_path):
    from repro import learnability

    config, place = load_profile(QUICK), tmp_path
    run = Run.of(config, "single", 3)
    paper = learnability.cache_path(place, config, run, ["paper"])
    both = learnability.cache_path(place, config, run, ["paper", "pose"])
    assert paper != both and paper.name.startswith("seed=0003-")
    assert both == learnability.cache_path(place, config, run, ["pose", "paper"])


@pytest.mark.parametrize("damage", ["cut", "empty", "npy", "lacks"])
def test_kept_populations_that_cannot_be_read_are_found(damage, tmp_path):
    import numpy as np

    from repro import learnability

    path = tmp_path / "p.npz"
    learnability.save(_populations([[1, 2], [3, 1]]), path)
    if damage == "cut":
        path.write_bytes(path.read_bytes()[:200])
    elif damage == "empty":
        path.write_bytes(b"")
    elif damage == "npy":
        np.save(tmp_path / "p.npy", np.zeros(3))
        (tmp_path / "p.npy").rename(path)
    sets = ["paper", "pose"] if damage == "lacks" else ["paper"]
    why = learnability.unreadable(path, sets)
    assert why and ("seen_pose" in why if damage == "lacks" else True), why


def test_kept_populations_changed_inside_are_one_line(tmp_path):
    from repro import learnability
    from repro.errors import StoreError

    path = tmp_path / "p.npz"
    learnability.save(_populations([[1, 2], [3, 1]]), path)
    data = bytearray(path.read_bytes())
    at = data.rindex(b"\x93NUMPY") + 128 + 8  # inside the last array's values (stored)
    data[at] ^= 0xFF
    path.write_bytes(bytes(data))
    assert learnability.unreadable(path, ["paper"]) is None  # its list of arrays is whole
    with pytest.raises(StoreError, match=naming(path, "remove")):
        learnability.load(path)


@pytest.mark.slow
def test_learnability_keeps_populations_per_feature_sets_and_remakes_unreadable_ones(
        tmp_path, capsys):
    from command_line import exit_code, refused

    argv = ["learnability", "--profile", str(QUICK), "--runs", "1", "--every", "1", "--sizes",
            "2", "--root", str(tmp_path), "--jobs", "1", "--set", "run.duration_s=20"]
    assert exit_code([*argv, "--features", "paper"]) == 0
    assert exit_code([*argv, "--features", "paper,pose", "--force"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert [line.split(" |")[0] for line in out[-2:]] == ["| paper", "| pose"], out
    kept = sorted(tmp_path.rglob("*.npz"))
    assert [p.name.split("-")[-1] for p in kept] == ["paper+pose.npz", "paper.npz"]
    kept[0].write_bytes(kept[0].read_bytes()[:100])  # cut short, as by a full disk
    assert exit_code([*argv, "--features", "pose,paper", "--force"]) == 0
    err = capsys.readouterr().err
    assert f"note: {kept[0]} cannot be read" in err and "populations of run 1 of 1" in err
    assert exit_code([*argv, "--features", "paper", "--every", "50", "--force"]) == 2
    refused(capsys, "--every 50")


DEEP = '{"physics": ' + '{"x": ' * 100_000 + "1" + "}" * 100_001  # JSON no reader can hold


def test_a_run_whose_provenance_is_nested_too_deeply_is_one_line(quick_runs, tmp_path, capsys):
    from command_line import exit_code, refused

    from repro import store

    made = Run.of(load_profile(QUICK), "single", 0).place(quick_runs)
    tables = {name: t.replace_schema_metadata(None) for name, t in store.read_run(made).items()}
    run = tmp_path / "deep"  # written whole by the store, so its integrity check holds
    store.write_run(run, tables, provenance={**store.read_provenance(made), "config": DEEP},
                    timing={})
    assert exit_code(["replay", str(run)]) == 2
    refused(capsys, run, "nested")


def test_a_timing_file_nested_too_deeply_is_a_store_error(tmp_path):
    from repro import store

    (tmp_path / store.TIMING).write_text("[" * 100_000 + "]" * 100_000)
    with pytest.raises(store.StoreError, match=naming(store.TIMING)):
        store.read_timing(tmp_path)


def test_ctrl_c_inside_a_callback_from_c_is_raised_again_not_lost():
    """numba's compiler calls back into llvmlite's Python through ctypes, which swallows an
    exception raised there: a Ctrl-C there once let a run finish, be saved and exit 0."""
    import threading

    from repro import cli

    came = threading.Event()
    before = signal.signal(signal.SIGINT, lambda *_: came.set())
    try:
        fake = compile("def notify(handler):\n    return handler(2, sys._getframe())\n",
                       "/x/llvmlite/binding/executionengine.py", "exec")
        scope = {"sys": sys}
        exec(fake, scope)
        assert scope["notify"](cli._on_sigint) is None  # not raised inside the callback
        deadline = time.monotonic() + 5
        while not came.is_set() and time.monotonic() < deadline:
            time.sleep(0.01)  # the main thread takes the signal between bytecodes
        assert came.is_set()
    finally:
        signal.signal(signal.SIGINT, before)
    with pytest.raises(KeyboardInterrupt):
        cli._on_sigint(signal.SIGINT, sys._getframe())


RUN = ["run", "--condition", "single", "--seed", "0", "--profile", str(QUICK)]


def _command(monkeypatch, body):
    """``repro run`` made to do ``body()`` instead of its run."""
    from repro.cli import runs

    def run(args):
        body()
        return 0

    monkeypatch.setattr(runs, "cmd_run", run)


def test_a_command_runs_with_ctrl_c_guarded_and_the_handler_is_put_back(monkeypatch):
    from command_line import exit_code

    from repro import cli

    seen = []
    _command(monkeypatch, lambda: seen.append(signal.getsignal(signal.SIGINT)))
    # Python's own handler, whatever the test process inherited (under nohup or `&` an
    # inherited SIGINT is ignored, and an ignored one stays ignored: the next test)
    outer = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        assert exit_code(RUN) == 0
        assert seen == [cli._on_sigint]
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    finally:
        signal.signal(signal.SIGINT, outer)


def test_an_ignored_ctrl_c_stays_ignored(monkeypatch):
    from command_line import exit_code

    seen = []
    _command(monkeypatch, lambda: seen.append(signal.getsignal(signal.SIGINT)))
    before = signal.signal(signal.SIGINT, signal.SIG_IGN)  # as under nohup, or `&`
    try:
        assert exit_code(RUN) == 0
    finally:
        signal.signal(signal.SIGINT, before)
    assert seen == [signal.SIG_IGN]


class _NoThread:
    """A ``threading.Thread`` that cannot start, as under a small ``ulimit -u``."""

    def __init__(self, *args, **kwargs):
        pass

    def start(self):
        raise RuntimeError("can't start new thread")


@pytest.mark.parametrize("fault", ["openblas", "thread"])
def test_a_thread_limit_is_said_to_be_one_not_an_interrupt(fault, monkeypatch, capsys):
    import threading

    from command_line import exit_code, refused

    def body():
        monkeypatch.setattr(threading, "Thread", _NoThread)
        if fault == "openblas":  # OpenBLAS raise(SIGINT)s when it cannot start its threads
            raise KeyboardInterrupt
        raise RuntimeError("can't start new thread")

    _command(monkeypatch, body)
    assert exit_code(RUN) == 2
    refused(capsys, "cannot start a thread", "ulimit -u")


def test_a_genuine_ctrl_c_is_still_an_interrupt(monkeypatch, capsys):
    from command_line import exit_code

    _command(monkeypatch, lambda: (_ for _ in ()).throw(KeyboardInterrupt))
    assert exit_code(RUN) == 130
    assert capsys.readouterr().err.startswith("repro: interrupted; ")


def test_a_fork_refused_for_want_of_processes_names_the_limit(monkeypatch):
    import errno
    import resource

    from repro import cli

    monkeypatch.setattr(resource, "getrlimit", lambda which: (64, 64))
    hint = cli.limit_hint(BlockingIOError(errno.EAGAIN, "Resource temporarily unavailable"))
    assert "64 processes" in hint and "ulimit -u" in hint


HANG = "import sys, time\nif '--multiprocessing-fork' in sys.argv:\n    time.sleep(600)\n"


@pytest.mark.parametrize("argv", [
    ["table1", "--runs", "2", "--conditions", "single", "--workers", "2", "--set",
     "run.duration_s=5,name=quick5"],
    ["run", "--condition", "single", "--seed", "0", "--jobs", "2", "--duration", "5"],
])
def test_workers_that_hang_at_start_are_one_line_not_a_wait_for_ever(argv, tmp_path,
                                                                       monkeypatch, capsys):
    """A sitecustomize that waits in every worker: the batch once waited with no end."""
    import os

    from command_line import exit_code, refused

    from repro import pool

    (tmp_path / "site").mkdir()
    (tmp_path / "site" / "sitecustomize.py").write_text(HANG)
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(tmp_path / "site"),
                                                      os.environ.get("PYTHONPATH", "")]))
    monkeypatch.setattr(pool, "START_S", 2.0)
    root = tmp_path / "runs"
    assert exit_code([*argv, "--profile", str(QUICK), "--root", str(root)]) == 2
    refused(capsys, "did not start within 2 s", "sitecustomize", progress=True)
    assert not [p for p in root.rglob("*") if p.is_file()]  # no run, and no claim left


@pytest.mark.parametrize(("argv", "named"), [
    (["--arena=nan,5:0,6"], "nan,5:0,6"), (["--arena=inf,5:0,6"], "inf"),
    (["--arena=-5,5:0,nan"], "0,nan"), (["--arena=-5,5:1e9,6"], "1e9"),
    (["--arena=-5e300,5:0,6"], "-5e300"), (["--arena=-5,5"], "-5,5"),
    (["--profile", "nosuch", "--arena=-5,5:0,6"], "nosuch"),
    (["--profile", "paper"], "--arena"),
])
def test_the_deception_benchmark_refuses_what_no_arena_holds_in_one_line(argv, named,
                                                                         monkeypatch, capsys):
    from benchmarks import deception

    monkeypatch.setattr(deception, "_climbs", lambda *a: pytest.fail("a climb was made"))
    monkeypatch.setattr(deception, "_scales_report", lambda *a: pytest.fail("it measured"))
    with pytest.raises(SystemExit) as stop:
        deception.main(argv)
    assert stop.value.code == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith("python -m benchmarks.deception: error: "), err
    assert named in err[0], err


@pytest.mark.parametrize("argv", [
    ["table1", "--runs", "1", "--conditions", "single", "--workers", "1", "--set",
     "run.duration_s=5,name=quick5"],
    ["run", "--condition", "single", "--seed", "0", "--duration", "5"],
])
def test_a_module_hiding_pybullet_on_the_path_is_one_line(argv, tmp_path):
    """A pybullet.py on PYTHONPATH once gave a 38-line ImportError traceback, after planning."""
    import os

    from command_line import refusal

    (tmp_path / "site").mkdir()
    (tmp_path / "site" / "pybullet.py").write_text('raise ImportError("not the real one")\n')
    env = {**os.environ, "PYTHONPATH": str(tmp_path / "site")}
    done = subprocess.run([sys.executable, "-m", "repro", *argv, "--profile", str(QUICK),
                           "--root", str(tmp_path / "runs")], capture_output=True, text=True,
                          env=env, timeout=300)
    assert done.returncode == 2
    refusal(done.stderr, "not the real one", tmp_path / "site" / "pybullet.py", "PYTHONPATH",
            progress=True)
    assert not (tmp_path / "runs").exists() or not list((tmp_path / "runs").rglob("*.parquet"))
