"""The Python API (repro.api): the same runs, tables and sweeps as the command line."""

import subprocess
import sys

import pandas as pd
import pytest
from command_line import exit_code
from testdata import QUICK, TOP

import repro
from repro import results_tree
from repro.catalog import KEY, columns, switches
from repro.errors import ReproError, StoreError
from repro.experiment import Run

RESULTS = TOP / "results"


@pytest.fixture(scope="module")
def made(tmp_path_factory):
    """One quick allied run made by repro.run under a root, and the same by `repro run`."""
    api_root, cli_root = tmp_path_factory.mktemp("api"), tmp_path_factory.mktemp("cli")
    one = repro.run(profile=QUICK, condition="allied", seed=3, duration=20, root=api_root)
    assert exit_code(["run", "--profile", str(QUICK), "--condition", "allied", "--seed", "3",
                      "--duration", "20", "--root", str(cli_root), "--jobs", "1"]) == 0
    return one, api_root, cli_root


def test_a_run_from_python_writes_the_bytes_repro_run_writes(made):
    one, api_root, cli_root = made
    assert one.path == Run.at(one.path).place(api_root)
    there = sorted(p.relative_to(api_root) for p in api_root.rglob("*.parquet"))
    assert there and there == sorted(p.relative_to(cli_root) for p in cli_root.rglob("*.parquet"))
    for name in there:
        assert (api_root / name).read_bytes() == (cli_root / name).read_bytes(), name


def test_a_run_in_memory_is_the_run_saved_and_read_back(made):
    one, _, _ = made
    again = repro.run(profile=QUICK, condition="allied", seed=3, duration=20)
    back = repro.read_run(one.path)
    assert again.path is None and back.path == one.path
    for result in (again, back):
        for name in ("generations", "preferences", "models"):
            pd.testing.assert_frame_equal(getattr(result, name), getattr(one, name))
        assert result.summary == one.summary
        assert result.config == one.config and (result.condition, result.seed) == ("allied", 3)
    assert list(one.generations.columns)[:3] == ["generation", "time_s", "best_id"]
    assert len(one.generations) == one.summary["generations"]
    assert len(one.preferences) == one.summary["preferences"]


def test_a_run_s_progress_bar_changes_nothing_it_makes(made, capsys):
    one, _, _ = made
    shown = repro.run(profile=QUICK, condition="allied", seed=3, duration=20, progress=True)
    assert "virtual s" in capsys.readouterr().err
    pd.testing.assert_frame_equal(shown.generations, one.generations)
    assert shown.summary == one.summary


def test_replay_of_a_run_and_of_its_saved_result_is_identical(made, tmp_path):
    one, _, _ = made
    replayed = repro.replay(one.path)
    assert replayed.identical and replayed.differences == {}
    saved = results_tree.save_summary(one.path, tmp_path / "results")
    assert repro.replay(saved).identical


def test_replay_says_which_table_differs(made, monkeypatch):
    import repro.events

    one, _, _ = made
    simulate = repro.events.simulate

    def one_generation_short(*args, **kwargs):
        tables, provenance, timing = simulate(*args, **kwargs)
        tables["generations"] = tables["generations"].slice(1)
        return tables, provenance, timing

    monkeypatch.setattr(repro.events, "simulate", one_generation_short)
    replayed = repro.replay(one.path)
    assert not replayed.identical and list(replayed.differences) == ["generations"]
    assert "generations" in replayed.differences["generations"]


def test_replay_says_what_repro_replay_says(made, monkeypatch, capsys, tmp_path):
    """Both read and compare through repro.replays: the same line for the same difference,
    of a run directory and of a saved result."""
    import repro.events

    one, _, _ = made
    simulate = repro.events.simulate

    def one_answer_fewer(*args, **kwargs):
        tables, provenance, timing = simulate(*args, **kwargs)
        tables["summary"] = tables["summary"].set_column(
            tables["summary"].schema.get_field_index("preferences"), "preferences",
            [[one.summary["preferences"] - 1]])
        return tables, provenance, timing

    monkeypatch.setattr(repro.events, "simulate", one_answer_fewer)
    result = results_tree.save_summary(one.path, tmp_path / "results")
    for saved in (one.path, result):
        line = repro.replay(saved).differences["summary"]
        capsys.readouterr()
        assert exit_code(["replay", str(saved), "--jobs", "1"]) == 1
        assert capsys.readouterr().out == f"differs: summary\n  {line}\n"


def test_set_and_the_named_overrides_are_what_the_command_line_makes(tmp_path):
    config = repro.configure(QUICK, set={"clients.cadence_s": 20.0, "name": "quick20"},
                             duration=30)
    assert (config.name, config.clients.cadence_s, config.run.duration_s) == ("quick20", 20.0,
                                                                               30.0)
    with pytest.raises(ReproError, match="set twice"):
        repro.configure(QUICK, set={"run.duration_s": 10.0}, duration=30)
    with pytest.raises(ReproError, match="name of their own"):  # saved under quick's name
        repro.run(profile=QUICK, condition="single", seed=0, set={"clients.cadence_s": 20.0},
                  root=tmp_path)
    with pytest.raises(ValueError, match="clients.nobody"):
        repro.configure(QUICK, set={"clients.nobody": 1})
    with pytest.raises(ReproError, match="condition"):
        repro.run(profile=QUICK, condition="crowd", seed=0)
    assert not any(tmp_path.iterdir())


def test_table1_is_the_committed_table1_csv():
    table = repro.table1("code_pose", runs=30)
    committed = pd.read_csv(RESULTS / "code_pose" / "cadence=60" / "table1.csv", dtype=str,
                            keep_default_na=False)
    assert list(table.columns) == list(committed.columns)
    assert list(table["quantity"]) == list(committed["quantity"])
    assert list(table["paper"]) == list(committed["paper"])
    for column in ("paper_computed", "ours"):
        expected = [float(v) if v else float("nan") for v in committed[column]]
        pd.testing.assert_series_equal(table[column], pd.Series(expected, name=column))
    rate = table[table.quantity == "rate"].set_index("condition")["ours"]
    assert rate["single"] == pytest.approx(16 / 30)


def test_sweep_is_the_committed_sweep_csv_and_its_trends():
    frame = repro.sweep("epsilon", [0, 0.1, 0.2, 0.3], profile="code_pose",
                        conditions=["single", "allied"])
    place = RESULTS / "code_pose" / "sweep-epsilon"
    pd.testing.assert_frame_equal(frame, pd.read_csv(place / "sweep.csv",
                                                     dtype={"condition": str, "measure": str}))
    pd.testing.assert_frame_equal(frame.attrs["trend"], pd.read_csv(
        place / "trend.csv", dtype={"condition": str, "measure": str}))


def test_sweep_and_table1_refuse_bad_input_in_one_line(tmp_path):
    with pytest.raises(ReproError, match="unknown axis 'crowd'"):
        repro.sweep("crowd", [1, 2])
    with pytest.raises(ReproError, match="single"):  # the users axis changes two-user runs
        repro.sweep("users", [2, 4], profile="code_pose", conditions=["single"])
    with pytest.raises(StoreError, match=f"{TOP / 'result'} does not exist"):  # results/'s typo
        repro.table1("code_pose", runs=30, results=TOP / "result")
    with pytest.raises(StoreError, match="no complete runs"):
        repro.table1(QUICK, runs=1, results=None, root=tmp_path)


def test_load_results_is_every_committed_run_once_with_its_switches():
    frame = repro.load_results(RESULTS)
    files = sorted(RESULTS.rglob("seed=*.parquet"))
    assert len(frame) == len(files)
    assert sorted(frame["file"]) == sorted(f.as_posix() for f in files)
    assert tuple(frame.columns) == columns()
    assert not frame.duplicated(list(KEY)).any()
    paper = frame[frame.profile == "paper"]
    assert set(paper["root"]) == {RESULTS.as_posix(), (RESULTS / "libm").as_posix()}
    assert set(paper.groupby("root")["arithmetic"].unique().map(tuple)) == {("portable",),
                                                                           ("libm",)}
    assert paper.duplicated(["profile", "cadence_s", "condition", "index"]).any()  # the trap

    def at(profile):
        return frame[(frame.profile == profile) & (frame.cadence_s == 60)]

    assert set(at("code_pose-epsilon-0.2")["teacher_epsilon"]) == {0.2}
    assert set(at("code_pose-epsilon-0.2")["teacher"]) == {"mistake"}
    assert set(at("code_pose")["teacher_epsilon"]) == {0.0}  # the default, filled in
    assert set(at("code_pose-users-8")["users"]) == {8}
    assert set(at("code_pose-users-8")["condition_users"]) == {8}
    assert set(at("code_pose")["users"]) == {2}
    assert set(at("code_pose-cv-0.5")["timing_cv"]) == {0.5}
    assert set(at("code_pose")["features"]) == {"pose"}
    single = frame[frame.condition == "single"]
    assert set(single["condition_users"]) == {1}
    assert {"users", "opposing_users", "teacher", "teacher_beta", "timing", "timing_cv",
            "features", "arithmetic"} <= set(switches())


def test_load_results_reads_a_runs_root_and_refuses_a_missing_one(made, tmp_path):
    one, api_root, _ = made
    frame = repro.load_results(api_root)
    assert len(frame) == 1 and frame["file"][0] == one.path.as_posix()
    assert frame["root"][0] == api_root.as_posix()
    assert frame.iloc[0][list(one.summary)].to_dict() == one.summary
    with pytest.raises(StoreError, match="not a directory"):
        repro.load_results(tmp_path / "nowhere")


def test_import_repro_loads_neither_pandas_nor_the_api():
    code = ("import sys, repro, repro.cli; "
            "print('pandas' in sys.modules, 'repro.api' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, cwd=TOP)
    assert out.stdout.split() == ["False", "False"]
