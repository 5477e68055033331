"""One run as a pure function of (config, seed): determinism, the logs, the CLI's errors."""

import shutil
import subprocess
import sys

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
import synthetic
from command_line import exit_code, refused
from testdata import QUICK

from repro import results_tree, store, summary
from repro.cli import main
from repro.config import load_profile
from repro.events import simulate
from repro.events.costs import CostModel, to_us
from repro.experiment import Cell, Run

FILES = store.TABLES


@pytest.fixture(scope="module")
def config():
    return load_profile(QUICK)


@pytest.fixture(scope="module")
def allied(config, tmp_path_factory):
    root = tmp_path_factory.mktemp("runs")
    assert main(["run", "--profile", str(QUICK), "--root", str(root), "--condition", "allied",
                 "--seed", "3"]) == 0
    return Run(Cell("quick", config.clients.cadence_s), "allied", 3).place(root)


def _bytes(path):
    return {name: (path / f"{name}.parquet").read_bytes() for name in FILES}


def test_same_run_in_another_process_gives_the_same_bytes(allied, tmp_path):
    subprocess.run([sys.executable, "-m", "repro", "run", "--profile", str(QUICK), "--root",
                    str(tmp_path), "--condition", "allied", "--seed", "3"], check=True,
                   capture_output=True)
    again = next(tmp_path.glob("quick/*/allied/seed=0003"))
    assert _bytes(again) == _bytes(allied)


def test_same_run_in_one_process_gives_the_same_tables(config, allied):
    tables, provenance, _ = simulate(config, Run.of(config, "allied", 3))
    stored = store.read_run(allied)
    for name in FILES:
        assert tables[name].equals(stored[name].replace_schema_metadata(None)), name
    assert provenance["config_sha256"] == config.sha256()


def test_replay_says_identical(allied, capsys):
    assert main(["replay", str(allied)]) == 0
    assert capsys.readouterr().out.strip() == "identical"


def test_replay_notices_a_changed_table(allied, tmp_path, capsys):
    copy = tmp_path / "seed=0003"
    shutil.copytree(allied, copy)
    table = pq.read_table(copy / "generations.parquet")
    pq.write_table(table.slice(0, table.num_rows - 1), copy / "generations.parquet")
    assert main(["replay", str(copy)]) == 1
    out = capsys.readouterr().out
    assert out.startswith("differs: generations\n")
    assert f"{table.num_rows - 1} rows stored, {table.num_rows} made" in out


def test_replay_says_which_rows_and_columns_differ_and_by_how_much(allied, tmp_path, capsys):
    copy = tmp_path / "seed=0003"
    shutil.copytree(allied, copy)
    table = pq.read_table(copy / "generations.parquet")
    rows = table.to_pylist()
    was = rows[2]["best_sigma"]
    rows[2]["best_sigma"] = was + 0.25
    rows[4]["best_sigma"] = rows[4]["best_sigma"] + 0.125
    pq.write_table(pa.Table.from_pylist(rows, schema=table.schema), copy / "generations.parquet")
    assert main(["replay", str(copy)]) == 1
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == "differs: generations" and len(lines) == 2
    assert lines[1].strip() == (
        f"generations: 2 of {table.num_rows} rows differ (first: row 2), in best_sigma; "
        f"largest difference 0.25 in best_sigma, row 2 ({was + 0.25!r} stored, {was!r} made)")


@pytest.mark.slow
def test_a_saved_result_replays_by_its_summary(allied, tmp_path, capsys):
    saved = results_tree.save_summary(allied, tmp_path / "results")
    assert main(["replay", str(saved)]) == 0
    out, err = capsys.readouterr()
    assert out.strip() == "identical" and "holds a run's summary alone" in err
    row = pq.read_table(saved)
    edited = row.set_column(row.schema.get_field_index("preferences"), "preferences",
                            pa.array([row["preferences"][0].as_py() + 1]))
    pq.write_table(edited, saved)
    assert main(["replay", str(saved)]) == 1
    out = capsys.readouterr().out
    assert out.startswith("differs: summary\n") and "in preferences" in out


def test_a_run_saved_before_the_later_columns_replays_without_them(allied, tmp_path, capsys):
    copy = tmp_path / "seed=0003"
    shutil.copytree(allied, copy)
    synthetic.as_older(copy / "summary.parquet")
    assert summary.older(store.read_summary(copy))
    assert main(["replay", str(copy)]) == 0
    out, err = capsys.readouterr()
    assert out.strip() == "identical" and "made before its columns" in err


def test_a_different_seed_differs(config, allied):
    tables, _, _ = simulate(config, Run.of(config, "allied", 4))
    stored = store.read_run(allied)
    assert not tables["generations"].equals(stored["generations"].replace_schema_metadata(None))


def test_the_logs_are_consistent(config, allied):
    t = store.read_run(allied)
    gens, prefs, models = (t[n].to_pydict() for n in ("generations", "preferences", "models"))
    times = np.array(gens["time_s"])
    assert (np.diff(times) > 0).all() and times[-1] <= config.run.duration_s
    assert gens["generation"] == list(range(len(times)))
    assert gens["evaluations"][0] == config.evolution.population
    assert all(1 <= e < config.evolution.population for e in gens["evaluations"][1:])
    assert set(gens["rule"]) <= {"none", "u0", "u1", "coll", "indiv"}
    # each user answers at most once per cadence; the first answer is the only wait
    for user in (0, 1):
        answered = np.array(prefs["time_s"])[np.array(prefs["user"]) == user]
        assert (np.diff(answered) >= config.clients.cadence_s - 1e-9).all()
    assert prefs["time_s"][0] <= times[1]
    # the rightmost surrogates always chose the larger x at the middle step
    for new, against, x_new, x_against, winner in zip(
            prefs["new_id"], prefs["against_id"], prefs["new_x_middle"],
            prefs["against_x_middle"], prefs["winner_id"], strict=True):
        assert winner == (new if x_new >= x_against else against)
    assert set(models["model"]) <= {"u0", "u1", "coll"}
    row = t["summary"].to_pylist()[0]
    assert row["generations"] == len(times)
    assert row["generations_collective"] == gens["rule"].count("coll")
    assert row["preferences"] == len(prefs["time_s"])
    ended = [n > 0 for n in gens["ended_above"]]
    streaks = "".join("x" if e else " " for e in ended).split()
    assert row["ended_share"] == sum(ended) / len(ended)
    assert row["longest_streak"] == max(map(len, streaks), default=0)
    costs = CostModel(config.cost)  # each training's updates and checks, at the model's cost
    blocked_us = sum(costs.training(u) + costs.scoring(c)
                     for u, c in zip(models["updates"], models["checks"], strict=True))
    assert 0 < row["training_share"] == blocked_us / to_us(config.run.duration_s) < 1


def test_single_user_runs_use_one_model_only(config):
    tables, _, _ = simulate(config, Run.of(config, "single", 0))
    rules = set(tables["generations"].column("rule").to_pylist())
    assert rules <= {"none", "u0"} and "u0" in rules
    assert set(tables["preferences"].column("user").to_pylist()) == {0}


@pytest.mark.parametrize("argv, named", [
    (["run", "--condition", "duo", "--seed", "1"], ["--condition", "'duo'"]),
    (["run", "--condition", "single", "--seed", "1", "--cadence", "0"], ["--cadence", "0"]),
    (["run", "--condition", "single", "--seed", "-2"], ["--seed", "-2"]),
    (["run", "--condition", "single", "--seed", "1", "--profile", "nope"], ["'nope'"]),
    (["replay", "no/such/run"], ["no/such/run"]),
])
def test_bad_input_is_one_line_and_exit_2(argv, named, capsys):
    assert exit_code(argv) == 2
    refused(capsys, *named)


def test_an_existing_run_is_kept_without_force(allied, capsys):
    before = _bytes(allied)
    root = allied.parents[3]
    assert main(["run", "--profile", str(QUICK), "--root", str(root), "--condition", "allied",
                 "--seed", "3"]) == 2
    refused(capsys, allied, "--force")
    assert _bytes(allied) == before


def test_a_corrupt_run_is_one_line_and_exit_2(allied, tmp_path, capsys):
    copy = tmp_path / "seed=0003"
    shutil.copytree(allied, copy)
    (copy / "models.parquet").write_bytes(b"not parquet")
    assert main(["replay", str(copy)]) == 2
    refused(capsys, copy / "models.parquet")


def test_a_run_in_a_log_says_how_far_it_is_at_each_tenth(tmp_path, capsys):
    assert main(["run", "--profile", str(QUICK), "--root", str(tmp_path), "--condition",
                 "single", "--seed", "5", "--jobs", "1"]) == 0
    lines = [line for line in capsys.readouterr().err.splitlines() if "virtual s," in line]
    assert 5 <= len(lines) <= 10, lines
    assert all(line.startswith("generation ") and line.endswith(" left") for line in lines)
    told = [int(line.split(", ")[1].split("/")[0]) for line in lines]
    assert told == sorted(told) and told[-1] >= 72
