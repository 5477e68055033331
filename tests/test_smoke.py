"""`make smoke` (benchmarks/smoke.py) fails, in one line, when any of its steps fails.

The steps' commands are a stand-in for ``repro`` here (a few lines of Python), which does what
the real one does or breaks the step it is told to, so no run is made.
"""

import sys

import pytest

from benchmarks import smoke

FAKE = """\
import shutil, sys, time
from pathlib import Path
BROKEN, TABLE = {broken!r}, Path({table!r})
command = sys.argv[1]
if command == BROKEN == "run":
    sys.exit("boom: the run failed")
if command == "run" and BROKEN == "hang":
    time.sleep(30)
if command == "replay":
    print("generations.parquet differs" if BROKEN == "replay" else "identical")
if command == "table1":
    out = Path(sys.argv[sys.argv.index("--out") + 1])
    out.mkdir(parents=True)
    for name in ("table1.md", "table1.csv"):
        shutil.copy(TABLE / name, out / name)
    if BROKEN == "table1":
        (out / "table1.csv").write_text("condition,wins\\n")
if command == "--help":
    print("nothing useful" if BROKEN == "help" else "usage: repro [-h] ...")
"""


def check(tmp_path, monkeypatch, capsys, broken: str) -> tuple[int, str, str]:
    """Run the smoke check with the stand-in told to break ``broken``: (status, out, err)."""
    fake = tmp_path / "fake_repro.py"
    fake.write_text(FAKE.format(broken=broken, table=str(smoke.TABLE)))
    monkeypatch.setattr(smoke, "REPRO", [sys.executable, str(fake)])
    status = smoke.main([])
    out, err = capsys.readouterr()
    return status, out, err


def test_the_smoke_check_passes_when_every_step_does(tmp_path, monkeypatch, capsys):
    status, out, err = check(tmp_path, monkeypatch, capsys, broken="")
    assert (status, err) == (0, "")
    assert [line.split()[1] for line in out.splitlines()[:-1]] == [
        "import", "run", "replay", "table1", "help"]
    assert out.splitlines()[-1].startswith("smoke: all passed in ")


@pytest.mark.parametrize(("broken", "reason"), [
    ("run", "smoke: run failed: exit status 1: boom: the run failed"),
    ("replay", "smoke: replay failed: said 'generations.parquet differs', not 'identical'"),
    ("table1", f"smoke: table1 failed: table1.csv is not the committed "
               f"{smoke.TABLE / 'table1.csv'}"),
    ("help", "smoke: help failed: printed no usage"),
])
def test_a_step_that_fails_fails_the_check_in_one_line_and_stops_it(
        tmp_path, monkeypatch, capsys, broken, reason):
    status, out, err = check(tmp_path, monkeypatch, capsys, broken)
    assert (status, err) == (1, reason + "\n")
    assert f"smoke: {broken} ok" not in out and "all passed" not in out
    steps = ["import", "run", "replay", "table1", "help"]
    after = steps[steps.index(broken) + 1:]
    assert not any(f"smoke: {name} ok" in out for name in after)


def test_a_step_that_hangs_fails_at_the_timeout(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(smoke, "TIMEOUT_S", 2)
    status, _, err = check(tmp_path, monkeypatch, capsys, broken="hang")
    assert (status, err) == (1, "smoke: run failed: took more than 2 s\n")


def test_the_smoke_check_takes_no_arguments(capsys):
    with pytest.raises(SystemExit) as stopped:
        smoke.main(["--fast"])
    assert stopped.value.code == 2
    assert len(capsys.readouterr().err.splitlines()) == 1
