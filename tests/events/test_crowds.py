"""Users as configuration: crowds, imperfect teachers and human timing (issue 32, items 1-2)."""

import json

import numpy as np
import pytest
from command_line import exit_code, naming, refused
from testdata import QUICK, TOP

from benchmarks import determinism
from repro import results_tree, seeding
from repro.algo import diagnostics, score
from repro.algo.preferences import UserTable, first_pairs
from repro.algo.surrogates import CRITERIA
from repro.algo.teachers import TEACHERS, Exact, Mistake
from repro.axes import AXES, XLABEL_WIDTH
from repro.config import ConfigError, from_dict, load_profile
from repro.events import simulate
from repro.events.timings import TIMINGS, Lognormal, Timing
from repro.experiment import USERS, Cell, Run, users

CROWD = {"clients.users": 4, "clients.opposing_users": 2}


def test_the_presets_are_the_users_at_the_switches_defaults(quick_config):
    for condition, strategies in USERS.items():
        assert users(condition, quick_config.clients) == strategies
    paper = load_profile("paper")
    assert paper.replace(**{"clients.users": 2, "clients.opposing_users": 1,
                            "clients.teacher": "exact"}).sha256() == paper.sha256()


def test_a_crowd_is_its_rightmost_users_then_its_leftmost_ones():
    clients = load_profile("paper").replace(**CROWD).clients
    assert users("allied", clients) == ("rightmost",) * 4
    assert users("opposing", clients) == ("rightmost", "rightmost", "leftmost", "leftmost")
    assert users("single", clients) == ("rightmost",)


@pytest.mark.parametrize(("overrides", "named"), [
    ({"clients.users": 9}, ["clients.users", "9"]),
    ({"clients.users": 1}, ["clients.users", "1"]),
    ({"clients.users": 3, "clients.opposing_users": 3}, ["clients.opposing_users", "3"]),
    ({"clients.teacher": "oracle"}, ["clients.teacher", "'oracle'"]),
    ({"clients.timing": "normal"}, ["clients.timing", "'normal'"]),
    ({"clients.teacher_epsilon": 1.5}, ["clients.teacher_epsilon", "1.5"]),
])
def test_a_bad_crowd_or_teacher_names_its_key(overrides, named):
    with pytest.raises(ConfigError, match=naming(*named)):
        load_profile("paper").replace(**overrides)


def test_a_crowd_needs_two_controllers_of_its_own_per_user(quick_config):
    with pytest.raises(ConfigError, match=naming("clients.users", "6", "evolution.population")):
        quick_config.replace(**{"clients.users": 6})  # the quick population is 10
    assert first_pairs(ranked_front_ids=[5], ranked_population_ids=[5, 4, 3, 2, 1, 0],
                       n_users=3) == [(5, 4), (3, 2), (1, 0)]


def _paper_rules(scores, errors):
    """The paper's rules 1-3 for two users, as the paper states them."""
    if "u0" in scores and "u1" in scores:
        if "coll" in scores and errors["coll"] < errors["u0"] and errors["coll"] < errors["u1"]:
            return scores["coll"], "coll"
        return np.maximum(scores["u0"], scores["u1"]), "indiv"
    for name in ("u0", "u1", "coll"):
        if name in scores:
            return scores[name], name
    return np.full(5, 0.5), "none"


def test_the_crowds_rule_is_the_papers_for_two_users():
    rng = np.random.default_rng(7)
    for _ in range(300):
        present = [n for n in ("u0", "u1", "coll") if rng.random() < 0.7]
        scores = {n: rng.random(5) for n in present}
        errors = {n: float(rng.integers(0, 4)) for n in present}  # ties happen
        sigma, rule = score.coordinate(scores=scores, errors=errors, initial=0.5, size=5)
        want, want_rule = _paper_rules(scores, errors)
        assert rule == want_rule and np.array_equal(sigma, want)


def test_in_a_crowd_the_collective_must_beat_every_user():
    scores = {"u0": np.array([0.1, 0.9]), "u1": np.array([0.8, 0.2]),
              "u2": np.array([0.3, 0.3]), "coll": np.array([0.5, 0.5])}
    beaten = {"u0": 2.0, "u1": 3.0, "u2": 1.0, "coll": 1.5}
    sigma, rule = score.coordinate(scores=scores, errors=beaten, initial=0.5, size=2)
    assert rule == "indiv" and sigma.tolist() == [0.8, 0.9]
    sigma, rule = score.coordinate(scores=scores, errors={**beaten, "coll": 0.5}, initial=0.5,
                                   size=2)
    assert rule == "coll" and sigma.tolist() == [0.5, 0.5]
    only = {"u2": scores["u2"], "coll": scores["coll"]}
    assert score.coordinate(scores=only, errors=beaten, initial=0.5, size=2)[1] == "u2"
    with pytest.raises(ValueError, match=naming("'u01'")):
        score.coordinate(scores={"u01": scores["u0"]}, errors={"u01": 0.0}, initial=0.5, size=2)


def test_each_teacher_answers_as_it_says():
    rng = np.random.default_rng(1)
    assert Exact().answer(0.0, None) is True and Exact().answer(-1e-9, None) is False
    assert all(Mistake(epsilon=1.0).answer(0.2, rng) is False for _ in range(50))
    assert all(Mistake(epsilon=0.0).answer(-0.2, rng) is False for _ in range(50))
    flips = np.mean([Mistake(epsilon=0.2).answer(0.3, rng) is False for _ in range(20_000)])
    assert abs(flips - 0.2) < 0.015
    wins = np.mean([TEACHERS["stochastic"](beta=10.0).answer(0.1, rng) for _ in range(20_000)])
    assert abs(wins - 1 / (1 + np.exp(-1.0))) < 0.015
    skip = TEACHERS["skip"](threshold_m=0.05)
    assert skip.answer(0.04, rng) is None and skip.answer(-0.06, rng) is False
    equal = TEACHERS["equal"](threshold_m=0.05)
    assert equal.answer(0.05, rng) is True
    coin = np.mean([equal.answer(0.01, rng) for _ in range(20_000)])
    assert abs(coin - 0.5) < 0.015


def test_each_timing_has_its_mean_and_spread():
    rng = np.random.default_rng(2)
    assert Timing(60_000_000).wait_us(None) == 60_000_000
    assert Lognormal(60_000_000, cv=0.0).wait_us(None) == 60_000_000
    for timing, cv in ((TIMINGS["exponential"](60_000_000), 1.0),
                       (Lognormal(60_000_000, cv=0.5), 0.5), (Lognormal(60_000_000, cv=1.0), 1.0)):
        waits = np.array([timing.wait_us(rng) for _ in range(40_000)])
        assert abs(waits.mean() / 60e6 - 1) < 0.03
        assert abs(waits.std() / waits.mean() - cv) < 0.05


def test_a_skipped_insertion_leaves_the_table_as_it_was():
    table = UserTable(2)
    table.start_insertion(10, np.array([0.0, 1.0]))
    table.start_insertion(11, np.array([1.0, 1.0]))
    table.record(new_won=True)
    before = (table.ids, table.table, table.scores())
    assert table.start_insertion(12, np.array([2.0, 1.0])) == 11
    table.record(new_won=False)
    assert table.abandon() == 12
    assert (table.ids, table.table.tolist(), table.scores().tolist()) == (
        before[0], before[1].tolist(), before[2].tolist())
    assert table.pending is None and table.start_insertion(13, np.array([3.0, 0.0])) == 11
    with pytest.raises(RuntimeError, match="no insertion"):
        UserTable(2).abandon()


def test_each_users_streams_are_her_own_and_leave_the_runs_alone():
    seed = Run(Cell("paper", 60.0), "allied", 3).seed_sequence()
    mine = [seeding.user_streams(seed, u)["teacher"].random(4).tolist() for u in (0, 1)]
    assert mine[0] != mine[1] and mine[0] == seeding.user_streams(seed, 0)["teacher"].random(
        4).tolist()
    timing = seeding.user_streams(seed, 0)["timing"].random(4).tolist()
    run = [g.random(4).tolist() for g in seeding.streams(seed).values()]
    assert timing not in mine and not any(r in (*mine, timing) for r in run)


def _run(config, condition, **overrides):
    config = config.replace(**overrides)
    tables, _, _ = simulate(config, Run.of(config, condition, 1))
    return config, tables


@pytest.mark.slow
def test_a_crowd_run_trains_a_model_per_user_and_a_collective_one(quick_config):
    config = quick_config.replace(**CROWD)
    last = {}

    def agreement_of_user_1(server):  # as logged: user 1 judged by her own (rightmost) side
        if "u1" in server.predictions:
            x = np.array([b.x_middle for b in server._behaviors()])
            last["u1"] = diagnostics.pair_agreement(server.predictions["u1"],
                                                    CRITERIA["rightmost"].margins_x(x))

    tables, _, _ = simulate(config, Run.of(config, "opposing", 1), observe=agreement_of_user_1)
    assert tables["generations"].column("agree_u1").to_pylist()[-1] == pytest.approx(last["u1"])
    assert set(tables["preferences"].column("user").to_pylist()) == {0, 1, 2, 3}
    assert set(tables["models"].column("model").to_pylist()) == {"u0", "u1", "u2", "u3", "coll"}
    prefs = tables["preferences"].to_pylist()
    for row in prefs:  # users 2 and 3 are leftmost: each answer is her side's
        new_x, against_x = row["new_x_middle"], row["against_x_middle"]
        new_won = row["winner_id"] == row["new_id"]
        assert new_won == ((new_x >= against_x) if row["user"] < 2 else (new_x <= against_x))


@pytest.mark.slow
def test_a_skipping_teacher_answers_only_pairs_she_can_tell_apart(quick_config):
    config, tables = _run(quick_config, "allied", **{"clients.teacher": "skip",
                                                    "clients.teacher_threshold_m": 0.05})
    prefs = tables["preferences"].to_pylist()
    assert prefs and all(abs(r["new_x_middle"] - r["against_x_middle"]) >= 0.05 for r in prefs)
    _, exact = _run(quick_config, "allied")
    assert any(abs(r["new_x_middle"] - r["against_x_middle"]) < 0.05
               for r in exact["preferences"].to_pylist())


def test_a_mistaken_teacher_errs_and_a_leaving_user_stops(quick_config):
    leave = quick_config.run.duration_s / 2
    _, tables = _run(quick_config, "single", **{"clients.teacher": "mistake",
                                                "clients.teacher_epsilon": 0.4,
                                                "clients.timing": "exponential",
                                                "clients.leave_s": leave})
    prefs = tables["preferences"].to_pylist()
    wrong = [(r["winner_id"] == r["new_id"]) != (r["new_x_middle"] >= r["against_x_middle"])
             for r in prefs]
    assert any(wrong) and not all(wrong)
    assert prefs and max(r["time_s"] for r in prefs) <= leave


@pytest.mark.slow
def test_a_crowd_run_is_the_same_bytes_with_any_jobs_and_replays(tmp_path):
    profile = tmp_path / "crowd.toml"
    profile.write_text(f'extends = "{QUICK}"\nname = "quick-crowd"\n[clients]\nusers = 3\n'
                       f'teacher = "stochastic"\ntiming = "lognormal"\ntiming_cv = 0.5\n')
    assert determinism.check(str(profile), "allied", 2, [1, 2], tmp_path / "runs",
                             duration=None) == []


def _sweep(*argv, workers=("--workers", "1"), runs=1):
    return ["sweep", *argv, "--profile", str(QUICK), "--runs", str(runs), *workers]


@pytest.mark.slow
def test_a_sweep_of_users_makes_a_profile_a_point_and_rebuilds_from_results(tmp_path, capsys):
    results, root = tmp_path / "results", tmp_path / "runs"
    argv = _sweep("users", "--values", "3,2", "--conditions", "allied", "--root", str(root),
                  "--results", str(results), "--new-results")
    assert exit_code(argv) == 0
    assert "| measure | 2 | 3 |" in capsys.readouterr().out
    assert sorted(p.name for p in results.iterdir()) == ["quick", "quick-users-3"]
    assert sorted(p.name for p in (results / "quick" / "cadence=10").iterdir()) == ["allied"]
    place = results / "quick" / "sweep-users"
    made = {f.name: f.read_bytes() for f in place.iterdir()}
    assert set(made) == {"sweep.md", "sweep.csv", "trend.csv", "sweep.png"}
    assert made["sweep.csv"].startswith(b"users,condition,measure,")
    per_user = [line for line in made["sweep.csv"].decode().splitlines()
                if ",answers_per_user," in line]
    per_run = [line for line in made["sweep.csv"].decode().splitlines()
               if ",answers," in line]
    for users_, user_line, run_line in zip((2, 3), per_user, per_run, strict=True):
        assert float(user_line.split(",")[5]) * users_ == pytest.approx(
            float(run_line.split(",")[5]), rel=1e-5)
    for f in place.iterdir():
        f.unlink()
    assert exit_code(_sweep("users", "--values", "2,3", "--conditions", "allied", "--root",
                            str(tmp_path / "fresh"), "--results", str(results), "--saved-only",
                            workers=())) == 0
    assert {f.name: f.read_bytes() for f in place.iterdir()} == made


@pytest.mark.slow
def test_a_crowd_of_one_is_the_base_profiles_single_condition_end_to_end(tmp_path, capsys):
    """users = 1 makes (and then reads) the base profile's single runs, shown as each
    condition's point 1 like any other, and no profile of one user in a crowd."""
    import repro

    results, root = tmp_path / "results", tmp_path / "runs"
    short = ["--set", "run.duration_s=15,name=quick_short"]
    argv = _sweep("users", "--values", "1,2", "--root", str(root), "--results", str(results),
                  "--new-results", *short, runs=2)
    assert exit_code(argv) == 0
    out, err = capsys.readouterr()
    assert "users = 1: profile quick_short, its single runs (a crowd of one)" in err
    assert out.count("| measure | 1 | 2 |") == 2  # allied and opposing
    assert "At users = 1 a crowd of one is the single condition" in out
    saved = results / "quick_short" / "cadence=10"
    assert sorted(p.name for p in results.iterdir()) == ["quick_short"]
    assert sorted(p.name for p in saved.iterdir()) == ["allied", "opposing", "single"]
    single = results_tree.read_result(saved / "single" / "seed=0000.parquet")[0]
    place = results / "quick_short" / "sweep-users"
    made = {f.name: f.read_bytes() for f in place.iterdir()}
    rows = [line.split(",") for line in made["sweep.csv"].decode().splitlines()]
    at_one = {(r[1], r[2]): r for r in rows if r[0] == "1"}
    for condition in ("allied", "opposing"):
        assert float(at_one[condition, "answers"][5]) == single["preferences"]
        assert float(at_one[condition, "answers_per_user"][5]) == single["preferences"]
        assert at_one[condition, "collective_share"][3] == "0"  # n: one user has no collective
    trends = [line for line in made["trend.csv"].decode().splitlines()
              if line.startswith("answers_per_user,")]
    assert [t.split(",")[2] for t in trends] == ["4", "4"]  # n: point 1's runs are fitted too
    frame = repro.sweep("users", [1, 2], profile=QUICK, set={"run.duration_s": 15,
                                                                "name": "quick_short"},
                        runs=2, results=results, root=tmp_path / "fresh")
    from_python = {(r.condition, r.measure): r.mean for r in frame[frame.users == 1].itertuples()}
    assert from_python.keys() == at_one.keys()
    assert from_python["allied", "answers"] == float(at_one["allied", "answers"][5])
    for f in place.iterdir():
        f.unlink()
    assert exit_code(_sweep("users", "--values", "1,2", "--root", str(tmp_path / "fresh"),
                            "--results", str(results), "--saved-only", *short,
                            workers=(), runs=2)) == 0
    assert {f.name: f.read_bytes() for f in place.iterdir()} == made


def test_the_crowd_of_one_changes_no_config():
    code = load_profile("code")
    users_axis = AXES["users"]
    assert users_axis.point(code, 1).sha256() == code.sha256()
    assert users_axis.conditions_at(1, ["allied", "opposing"]) == ["single"]
    assert users_axis.conditions_at(2, ["allied", "opposing"]) == ["allied", "opposing"]
    assert not any(axis.is_single(1) for name, axis in AXES.items() if name != "users")


def test_the_point_that_is_the_base_experiment_is_the_base_profile():
    """Its runs are the base's: the key at the base's value, or a teacher or timing that is
    the paper's at the paper's value; any other point is a profile of its own."""
    code = load_profile("code")

    def names(axis, values, config=code):
        return [AXES[axis].point(config, v).name for v in values]

    assert names("users", (2, 4)) == ["code", "code-users-4"]
    assert names("epsilon", (0, 0.1)) == ["code", "code-epsilon-0.1"]
    assert names("cv", (0, 0.5)) == ["code", "code-cv-0.5"]
    assert names("leave", (0, 600)) == ["code", "code-leave-600"]
    assert names("beta", (10,)) == ["code-beta-10"]  # no beta is the paper's exact teacher
    crowd = code.replace(**{"clients.users": 4, "name": "crowd"})
    assert names("opposing_users", (0, 1), crowd) == ["crowd-opposing_users-0", "crowd"]
    assert names("users", (2,), crowd) == ["crowd-users-2"]
    mistaken = code.replace(**{"clients.teacher": "mistake", "clients.teacher_epsilon": 0.1,
                               "name": "mistaken"})
    assert names("epsilon", (0, 0.1), mistaken) == ["mistaken-epsilon-0", "mistaken"]
    stochastic = code.replace(**{"clients.teacher": "stochastic", "name": "stochastic"})
    assert names("epsilon", (0,), stochastic) == ["stochastic-epsilon-0"]
    assert AXES["epsilon"].point(code, 0.1).clients.teacher == "mistake"


def test_a_sweep_of_the_crowds_size_makes_no_single_user_runs(tmp_path):
    short = ["--set", "run.duration_s=15,name=quick_short"]
    assert exit_code(_sweep("users", "--values", "3", "--root", str(tmp_path), *short)) == 0
    made = tmp_path / "quick_short-users-3" / "cadence=10"
    assert sorted(p.name for p in made.iterdir()) == ["allied", "opposing"]


@pytest.mark.parametrize("name", sorted(AXES))
def test_each_axis_labels_its_figure_in_lines_a_panel_shows_whole(name):
    axis = AXES[name]
    label = axis.xlabel(marked=axis.paper is not None)
    assert max(len(line) for line in label.splitlines()) <= XLABEL_WIDTH
    assert " ".join(label.split()).startswith(" ".join(axis.label.split()))


@pytest.mark.parametrize(("argv", "named"), [
    (["users", "--values", "2,9"], ["--values", "clients.users", "9"]),
    (["users", "--values", "2.5"], ["--values", "clients.users", "2.5"]),
    (["threshold", "--values", "0.1"], ["threshold", "clients.teacher"]),
    (["opposing_users", "--values", "2"], ["--values", "clients.opposing_users", "2"]),
    (["users", "--values", "2,4", "--conditions", "single,allied"],
     ["--conditions", "users", "single"]),
    (["opposing_users", "--values", "1", "--conditions", "allied,opposing"],
     ["--conditions", "opposing_users", "allied"]),
])
def test_a_point_that_cannot_be_is_one_line_and_exit_2_before_any_run(argv, named, tmp_path,
                                                                       capsys):
    assert exit_code(_sweep(*argv, "--root", str(tmp_path))) == 2
    refused(capsys, *named)
    assert not any(tmp_path.iterdir())


def test_every_committed_results_config_keeps_its_identity():
    """The new switches at their defaults: each committed run's config is the same JSON, and
    a run of the paper's crowd has the paper's users (the crowd studies' runs have others)."""
    files = sorted((TOP / "results").glob("*/cadence=*/*/seed=*.parquet"))
    assert len(files) > 500
    configs = {}
    for file in files:
        _, made = results_tree.read_result(file)
        configs[made["config"]] = made["config_sha256"]
    papers_crowd = 0
    for text, sha in configs.items():
        config = from_dict(json.loads(text))
        assert (config.to_json(), config.sha256()) == (text, sha)
        if (config.clients.users, config.clients.opposing_users) == (2, 1):
            papers_crowd += 1
            for condition in USERS:
                assert users(condition, config.clients) == USERS[condition]
    assert 10 < papers_crowd < len(configs)
