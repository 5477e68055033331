"""The cadence sweep's measures: intervals, the trend test, the summary's later columns."""

import csv
import io
import math
import shutil

import numpy as np
import pytest
import synthetic
from command_line import naming

from repro import jobs, results_tree, store, summary
from repro.config import load_profile
from repro.experiment import Cell, Run
from repro.stats import write_sweep
from repro.stats.measures import MEASURES, estimate, trend

CONFIG = load_profile("paper").replace(name="synthetic")
BY_NAME = {m.name: m for m in MEASURES}


def row(condition="single", **fields):
    made = synthetic.summary(profile="synthetic", condition=condition, cadence_s=60.0,
                             index=0, success=False, generations=300, **fields)
    return made.to_pylist()[0]


def test_a_mean_has_students_interval_and_a_win_rate_wilsons():
    rows = [row(preferences=p) for p in (20, 24, 31, 25)]
    c = estimate(BY_NAME["answers"], rows)
    from scipy import stats

    low, high = stats.t.interval(0.95, 3, loc=25.0, scale=stats.sem([20, 24, 31, 25]))
    assert (c.n, c.runs, c.mean) == (4, 4, 25.0)
    assert math.isclose(c.low, low) and math.isclose(c.high, high)
    wins = [row(readings={"any_step": k < 3}) for k in range(10)]
    c = estimate(BY_NAME["win_any_step"], wins)
    assert c.mean == 0.3 and math.isclose(c.low, 0.1078, abs_tol=1e-4)  # Wilson, 3 of 10


def test_an_interval_stays_within_what_its_measure_can_take():
    c = estimate(BY_NAME["training_share"], [row(training_share=0.02), row(training_share=0.6)])
    assert c.low == 0.0 and c.high == 1.0 and math.isclose(c.mean, 0.31)
    c = estimate(BY_NAME["answers"], [row(preferences=2), row(preferences=60)])
    assert c.low == 0.0 < c.high


def test_runs_without_a_measure_are_counted_apart():
    rows = [row(training_share=0.2), row(training_share=0.3), row()]
    c = estimate(BY_NAME["training_share"], rows)
    assert (c.n, c.runs) == (2, 3) and math.isclose(c.mean, 0.25)
    assert estimate(BY_NAME["collective_share"], rows).n == 0  # a single user has no collective
    allied = row("allied", collective=75)
    assert estimate(BY_NAME["collective_share"], [allied]).mean == 0.25
    assert estimate(BY_NAME["answers_per_user"], [row("allied", preferences=50)]).mean == 25.0


def test_the_trend_is_the_slope_per_doubling_and_finds_a_real_one():
    rng = np.random.default_rng(0)
    by_cadence = {c: [row(preferences=int(1800 / c + rng.integers(0, 3))) for _ in range(10)]
                  for c in (15.0, 30.0, 60.0, 120.0)}
    t = trend(BY_NAME["answers"], by_cadence)
    assert t.n == 40 and t.slope < 0 and t.high < 0 and t.p < 1e-6
    rejected = [trend(BY_NAME["answers"],  # two runs a point: the normal would say 12.5%
                      {c: [row(preferences=int(rng.integers(20, 30))) for _ in range(2)]
                       for c in (15.0, 60.0, 240.0)}).p < 0.05 for _ in range(400)]
    assert 0.02 <= np.mean(rejected) <= 0.09  # no trend: rejected about 5% of the time
    line = trend(BY_NAME["answers"], {15.0: [row(preferences=8)] * 2,
                                      30.0: [row(preferences=4)] * 2})
    assert math.isclose(line.slope, -4) and line.low == line.high == line.slope
    assert math.isnan(line.p)  # every run on the line: nothing to test, not p = 0
    none = trend(BY_NAME["win_any_step"], by_cadence)  # nothing wins anywhere
    assert none.slope == 0 and math.isnan(none.p)
    assert math.isnan(trend(BY_NAME["answers"], {60.0: by_cadence[60.0]}).slope)


def test_no_slope_is_0_not_rounding_residue():
    by_cadence = {c: [row(longest_streak=v) for v in values]
                  for c, values in ((15.0, (1, 3, 2)), (30.0, (2, 1, 3)))}
    flat = trend(BY_NAME["longest_streak"], by_cadence)
    assert flat.slope == 0.0 and flat.low < 0 < flat.high and flat.p > 0.99
    ones = {c: [row(readings={"any_step": True})] * n for c, n in ((15.0, 5), (30.0, 5),
                                                                   (60.0, 10))}
    every = trend(BY_NAME["win_any_step"], ones)  # every run wins: on the line, slope 0
    assert every.slope == 0.0 and math.isnan(every.p)


def test_a_cadence_with_one_run_is_left_out_of_the_trend():
    rng = np.random.default_rng(1)
    by_cadence = {c: [row(preferences=int(rng.integers(20, 30))) for _ in range(5)]
                  for c in (15.0, 60.0)}
    alone = trend(BY_NAME["answers"], {**by_cadence, 240.0: [row(preferences=90)]})
    assert alone == trend(BY_NAME["answers"], by_cadence)  # 240 s is not fitted
    assert alone.n == 10 and math.isfinite(alone.low) and math.isfinite(alone.high)
    assert math.isnan(trend(BY_NAME["answers"], {15.0: by_cadence[15.0],
                                                 60.0: [row(preferences=25)]}).slope)


def test_a_fuller_summary_replaces_the_older_one_of_the_same_run_only(tmp_path):
    results = tmp_path / "results"
    path = synthetic.write(tmp_path / "runs", CONFIG, condition="single", index=0)
    old = results_tree.save_summary(path, results)
    before = old.read_bytes()
    assert summary.older(results_tree.read_result(old)[0])
    tables = synthetic.tables_for(profile="synthetic", condition="single", cadence_s=60.0,
                                  index=0, training_share=0.25, ended_share=0.1,
                                  longest_streak=4)
    fuller = tmp_path / "fuller" / path.relative_to(tmp_path / "runs")
    store.write_run(fuller, tables, provenance=synthetic.provenance(CONFIG), timing={})
    task = Run.of(CONFIG, "single", 0)
    assert jobs.unsaved([task], results=results, config=CONFIG) == []
    assert jobs.unsaved([task], results=results, config=CONFIG, older_too=True) == [task]
    assert results_tree.save_summary(fuller, results) == old and old.read_bytes() != before
    assert results_tree.read_result(old)[0]["longest_streak"] == 4
    assert jobs.unsaved([task], results=results, config=CONFIG, older_too=True) == []
    assert results_tree.save_summary(path, results) == old  # the older one does not come back
    assert results_tree.read_result(old)[0]["longest_streak"] == 4
    other = synthetic.tables_for(profile="synthetic", condition="single", cadence_s=60.0,
                                 index=0, generations=7, training_share=0.5, ended_share=0.0,
                                 longest_streak=0)
    shutil.rmtree(fuller)
    store.write_run(fuller, other, provenance=synthetic.provenance(CONFIG), timing={})
    with pytest.raises(store.StoreError, match=naming(fuller)):
        results_tree.save_summary(fuller, results)


def test_load_summaries_prefers_the_fuller_of_a_run_saved_twice(tmp_path):
    results = tmp_path / "results"
    results_tree.save_summary(
        synthetic.write(tmp_path / "old", CONFIG, condition="single", index=0), results)
    synthetic.write(tmp_path / "runs", CONFIG, condition="single", index=0,
                    training_share=0.5, ended_share=0.2, longest_streak=9)
    rows = results_tree.load_summaries(tmp_path / "runs", Cell("synthetic", 60.0),
                                results=results)
    assert [r["longest_streak"] for r in rows] == [9]


def test_a_sweep_shows_every_measure_the_runs_have(tmp_path):
    for cadence in (15.0, 60.0):
        config = CONFIG.replace(**{"clients.cadence_s": cadence})
        for condition in ("single", "allied"):
            for index in range(3):
                synthetic.write(tmp_path, config, condition=condition, index=index,
                                preferences=int(1800 / cadence) + index,
                                training_share=0.1 * index, ended_share=0.05,
                                longest_streak=index)
    text = write_sweep(tmp_path, profile="synthetic", conditions=("single", "allied"))
    out = tmp_path / "synthetic"
    for measure in MEASURES:  # synthetic runs have no models: no agreement, no Spearman
        shown = measure.label.replace("\n", " ") in text
        assert shown == (measure.name not in ("agreement", "spearman")), measure.name
    trends = {(r["measure"], r["condition"]): r
              for r in csv.DictReader(io.StringIO((out / "trend.csv").read_text()))}
    assert float(trends["answers", "single"]["slope_per_doubling"]) < 0
    assert float(trends["answers", "single"]["p"]) < 1e-3
    assert trends["collective_share", "single"]["slope_per_doubling"] == ""
    assert (out / "sweep.png").read_bytes()[:4] == b"\x89PNG"


def test_a_sweep_is_written_whole_or_not_at_all(tmp_path):
    for cadence in (15.0, 60.0):
        synthetic.write(tmp_path, CONFIG.replace(**{"clients.cadence_s": cadence}),
                        condition="single", index=0)
    out = tmp_path / "out"
    (out / "sweep.png").mkdir(parents=True)  # in the way of the last file
    with pytest.raises(IsADirectoryError, match="sweep.png"):
        write_sweep(tmp_path, profile="synthetic", out_dir=out)
    assert [p.name for p in out.iterdir()] == ["sweep.png"]  # nothing else, no temp files
