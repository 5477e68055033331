"""Bad input and faults, round four (issue 54): benchmarks that check nothing or leave orphans,
learning curves that trace back, lost stops, workers that never start. Each case gets a correct
result, or one line and exit status 2."""

import contextlib
import signal
import subprocess
import sys
import time

import pytest
from testdata import QUICK, TOP

from benchmarks import determinism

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
