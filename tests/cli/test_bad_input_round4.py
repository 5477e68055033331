"""Bad input, round four (issue 54): a round of its own on the surfaces since round three.

Each case is refused before anything runs, in one line on stderr that names the value given,
with exit status 2: paths no system or Parquet file can hold, every option of
``repro learnability``, ``benchmarks.determinism`` and ``benchmarks.deception``, values no run,
sweep or arena can hold. The count is in docs/usage.md ("Bad input"); :data:`CASES` is the
list. What made the round's failures (and their fixes) is in tests/cli/test_faults_round4.py
and tests/live/test_faults_round4.py.
"""

import pytest
from command_line import exit_code, refused
from testdata import QUICK

Q = str(QUICK)
NUL, NOT_UTF8 = "runs\x00x", "runs-\udcff"  # a NUL byte; a byte of no UTF-8 (surrogateescape)
PATHS = {  # each command's path option, the rest of its arguments
    "run --root": ["run", "--condition", "single", "--seed", "0", "--profile", Q, "--root"],
    "replay": ["replay"],
    "plot": ["plot"],
    "plot --out": ["plot", "runs/x", "--out"],
    "table1 --root": ["table1", "--profile", Q, "--runs", "1", "--root"],
    "table1 --results": ["table1", "--profile", Q, "--runs", "1", "--results"],
    "table1 --out": ["table1", "--profile", Q, "--runs", "1", "--out"],
    "sweep --results": ["sweep", "cadence", "--values", "10", "--profile", Q, "--results"],
    "probe --out": ["probe", "--profile", Q, "--n", "10", "--out"],
    "probe --run": ["probe", "--profile", Q, "--n", "10", "--run"],
    "persistence": ["persistence", "--profile", Q, "--"],
    "learning": ["learning", "--profile", Q, "--"],
    "paired a": ["paired", "--profile", Q, "--"],
    "learnability --root": ["learnability", "--profile", Q, "--root"],
    "learnability --out": ["learnability", "--profile", Q, "--out"],
    "serve --root": ["serve", "--profile", Q, "--condition", "single", "--root"],
}
CASES = [(f"{label}: {kind}", [*argv, path, *(["results"] if label == "paired a" else [])],
          "NUL byte" if path == NUL else "not UTF-8")
         for label, argv in PATHS.items() for kind, path in (("NUL", NUL), ("bytes", NOT_UTF8))]

LEARN = ["learnability", "--profile", Q]
CASES += [(f"learnability {' '.join(argv)}", [*LEARN, *argv], named) for argv, named in [
    (["--sizes", "abc"], "abc"), (["--sizes", "1"], "1"), (["--sizes", "65"], "65"),
    (["--sizes", "4,2"], "4,2"), (["--sizes", "2,2"], "2,2"), (["--sizes", ""], "--sizes"),
    (["--sizes", "2,,4"], "--sizes"), (["--sizes", "2.5"], "2.5"), (["--sizes", "-2"], "-2"),
    (["--sizes", "1e1"], "1e1"), (["--every", "0"], "0"), (["--every", "-1"], "-1"),
    (["--every", "1.5"], "1.5"), (["--every", "x"], "x"), (["--every", "1_0"], "1_0"),
    (["--runs", "0"], "0"), (["--runs", "1001"], "1001"), (["--runs", "nan"], "nan"),
    (["--features", "nosuch"], "nosuch"), (["--features", "paper,nosuch"], "nosuch"),
    (["--features", ","], "--features"), (["--features", "Paper"], "Paper"),
    (["--condition", "both"], "both"), (["--condition", ""], "--condition"),
    (["--jobs", "0"], "0"), (["--jobs", "-1"], "-1"), (["--jobs", "many"], "many"),
    (["--cadence", "0"], "0"), (["--cadence", "nan"], "nan"), (["--cadence", "-10"], "-10"),
    (["--set", "models.features=nosuch"], "nosuch"), (["--set", "nosuch=1"], "nosuch"),
    (["--root", ""], "--root"), (["--out", ""], "--out"),
]]
CASES += [(f"learnability --profile {name}", ["learnability", "--profile", name], named)
          for name, named in [("nosuch", "nosuch"), ("/no/such.toml", "/no/such.toml"),
                              ("", "''")]]

RUN = ["run", "--condition", "single", "--profile", Q]
CASES += [(f"run {' '.join(argv)}", [*RUN, *argv], named) for argv, named in [
    (["--seed", "-1"], "-1"), (["--seed", "x"], "x"), (["--seed", "1e3"], "1e3"),
    (["--seed", "99999999999999999999999"], "99999999999999999999999"),
    (["--seed", "0", "--duration", "0"], "0"), (["--seed", "0", "--duration", "nan"], "nan"),
    (["--seed", "0", "--duration", "inf"], "inf"), (["--seed", "0", "--duration", "-5"], "-5"),
    (["--seed", "0", "--jobs", "0"], "0"), (["--seed", "0", "--jobs", "x"], "x"),
    (["--seed", "0", "--cadence", "0"], "0"), (["--seed", "0", "--cadence", "inf"], "inf"),
]]

SERVE = ["serve", "--condition", "single", "--profile", Q]
CASES += [(f"serve {' '.join(argv)}", [*SERVE, *argv], named) for argv, named in [
    (["--port", "-1"], "-1"), (["--port", "65536"], "65536"), (["--port", "http"], "http"),
    (["--speed", "0"], "0"), (["--speed", "nan"], "nan"), (["--speed", "fast"], "fast"),
    (["--seed", "-3"], "-3"), (["--duration", "0"], "0"), (["--user", "robot"], "robot"),
]]

SWEEP = ["sweep", "--profile", Q, "--runs", "1"]
CASES += [(f"sweep {axis} --values {values}", [*SWEEP, axis, "--values", values], named)
          for axis, values, named in [
              ("cadence", "0", "0"), ("cadence", "-15", "-15"), ("cadence", "nan", "nan"),
              ("cadence", "15,15", "15"), ("cadence", "", "--values"),
              ("users", "0", "0"), ("users", "1.5", "1.5"), ("users", "99", "99"),
              ("users", "x", "x"), ("epsilon", "-0.1", "-0.1"), ("epsilon", "1.5", "1.5"),
              ("epsilon", "nan", "nan"), ("cv", "-1", "-1"), ("cv", "inf", "inf"),
              ("leave", "-5", "-5"), ("leave", "nan", "nan"), ("beta", "nan", "nan"),
              ("threshold", "inf", "inf"), ("opposing_users", "-1", "-1"),
              ("nosuch", "1", "nosuch"),
          ]]

TABLE = ["table1", "--profile", Q]
CASES += [(f"table1 {' '.join(argv)}", [*TABLE, *argv], named) for argv, named in [
    (["--runs", "0"], "0"), (["--runs", "-1"], "-1"), (["--runs", "x"], "x"),
    (["--workers", "0"], "0"), (["--workers", "x"], "x"),
    (["--conditions", "both"], "both"), (["--conditions", "single,,allied"], "--conditions"),
    (["--cadence", "0"], "0"), (["--set", "run.duration_s=-1,name=neg"], "-1"),
]]


@pytest.mark.parametrize(("label", "argv", "named"), CASES, ids=[c[0] for c in CASES])
def test_repro_refuses_in_one_line_before_anything_runs(label, argv, named, monkeypatch,
                                                        capsys, tmp_path):
    from repro import jobs

    monkeypatch.chdir(tmp_path)  # nothing a case might write lands in the checkout
    monkeypatch.setattr(jobs, "run_tasks", lambda *a, **k: pytest.fail("a batch started"))
    assert exit_code(argv) == 2, label
    refused(capsys, named)
    assert not list(tmp_path.rglob("*.parquet")), label


DETERMINISM = [
    (["--seeds", s], s or "''") for s in ["5-2", "abc", "1,1", "-1", "0-99999", "", "1-", "-",
                                          "0.5", "1e2", "0x10"]
] + [
    (["--jobs", j], j or "''") for j in ["0", "x", "-2", "1,0", "", ",", "1.5"]
] + [
    (["--conditions", c], n) for c, n in [("both", "both"), ("", "''"),
                                          ("single,nosuch", "nosuch"), ("Single", "Single")]
] + [
    (["--profile", p], p) for p in ["nosuch", "/no/such.toml"]
] + [
    (["--duration", d], d) for d in ["0", "-1", "nan", "inf", "x"]
] + [(["--nosuch"], "--nosuch")]


@pytest.mark.parametrize(("argv", "named"), DETERMINISM,
                         ids=[" ".join(a) for a, _ in DETERMINISM])
def test_the_determinism_check_refuses_in_one_line_before_any_run(argv, named, monkeypatch,
                                                                  capsys):
    from benchmarks import determinism

    monkeypatch.setattr(determinism, "check", lambda *a, **k: pytest.fail("a run was made"))
    with pytest.raises(SystemExit) as stop:
        determinism.main(["--no-busy", *argv])
    assert stop.value.code == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith("python -m benchmarks.determinism: error: ")
    assert named in err[0], err


DECEPTION = [f"--arena={a}" for a in [
    "nan,5:0,6", "5,nan:0,6", "-5,5:nan,6", "-5,5:0,nan", "inf,5:0,6", "-inf,5:0,6",
    "1e9,5:0,6", "-5,5:0,1e9", "101,5:0,6", "-5,5", "-5,5:0", "-5,5,1:0,6", "a,b:c,d", ":",
    "", "-5;5:0;6"]]


@pytest.mark.parametrize("arena", DECEPTION)
def test_the_deception_benchmark_refuses_an_arena_in_one_line_before_any_climb(arena,
                                                                             monkeypatch,
                                                                             capsys):
    from benchmarks import deception

    monkeypatch.setattr(deception, "_climbs", lambda *a: pytest.fail("a climb was made"))
    with pytest.raises(SystemExit) as stop:
        deception.main([arena])
    assert stop.value.code == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith("python -m benchmarks.deception: error: "), err
