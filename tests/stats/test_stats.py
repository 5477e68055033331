import csv
import io
import math
import random
import subprocess
import sys

import pytest
import synthetic
from command_line import naming

from repro import layout, results_tree, store
from repro.config import load_profile
from repro.experiment import Cell, Run
from repro.stats import (
    aggregate,
    ttest,
    ttest_from_stats,
    wilson,
    write_sweep,
    write_table1,
    ztest_larger,
)
from repro.stats.measures import MEASURES
from repro.stats.table1 import PAPER

CONFIG = load_profile("paper").replace(name="synthetic")
RULE = "final_each_generation"


def _normal_tail(z):
    """P(Z > z) for a standard normal Z."""
    return 0.5 * math.erfc(z / math.sqrt(2))


def test_the_papers_success_rate_tests_from_its_own_counts():
    z, p = ztest_larger(86, 300, 53, 300)
    assert z == pytest.approx(3.1932, abs=1e-4)
    # 7.03e-4: "p <= 7e-4" at the paper's one significant figure
    assert f"{p:.0e}" == "7e-04"
    z, p = ztest_larger(53, 300, 25, 300)
    assert z == pytest.approx(3.3990, abs=1e-4) and p <= 7e-4
    assert ztest_larger(53, 300, 86, 300)[1] > 0.99  # one-tailed: the other direction


def test_the_papers_other_tests_from_its_own_numbers():
    _, p = ztest_larger(538610, 777250, 397220, 744647)
    assert p < 1e-5
    for other in ("allied", "opposing"):
        a, b = PAPER["single"], PAPER[other]
        _, p = ttest_from_stats(mean_a=a.generations_mean, std_a=a.generations_std, n_a=300,
                                mean_b=b.generations_mean, std_b=b.generations_std, n_b=300)
        assert p < 1e-4


def test_tests_by_hand():
    # pooled: p = 3/8, se = sqrt(p (1 - p) (1/4 + 1/4))
    z, p = ztest_larger(2, 4, 1, 4)
    assert z == pytest.approx(0.25 / math.sqrt(0.375 * 0.625 * 0.5))
    assert p == pytest.approx(_normal_tail(z))
    low, high = wilson(1, 4)
    assert (low, high) == pytest.approx((0.04559, 0.69936), abs=1e-5)
    t, p = ttest([1.0, 2.0, 3.0], [4.0, 5.0, 6.0])
    assert t == pytest.approx(-3 / math.sqrt(2 / 3)) and p == pytest.approx(0.021312, abs=1e-6)
    assert all(math.isnan(v) for v in (*ztest_larger(0, 0, 1, 2), *wilson(0, 0),
                                       *ztest_larger(0, 5, 0, 5), *ttest([1.0], [2.0])))


HAND = [  # condition, index, success, generations, collective, side
    ("single", 0, True, 300, 0, "right"), ("single", 1, False, 310, 0, "none"),
    ("single", 2, False, 320, 0, "none"), ("single", 3, False, 330, 0, "none"),
    ("allied", 0, True, 250, 200, "right"), ("allied", 1, True, 260, 100, "right"),
    ("allied", 2, False, 270, 0, "none"), ("allied", 3, False, 220, 50, "none"),
    ("opposing", 0, True, 240, 120, "left"), ("opposing", 1, True, 250, 100, "right"),
    ("opposing", 2, False, 260, 10, "left"), ("opposing", 3, False, 250, 20, "none"),
]


def _write_hand(root, order):
    for i in order:
        condition, index, success, gens, coll, side = HAND[i]
        synthetic.write(root, CONFIG, condition=condition, index=index, success=success,
                        generations=gens, collective=coll, side=side)


def _csv(root):
    text = (Cell("synthetic", 60.0).place(root) / "table1.csv")
    return {(r["quantity"], r["condition"]): r for r in csv.DictReader(io.StringIO(
        text.read_text()))}


def test_table1_by_hand(tmp_path):
    _write_hand(tmp_path, range(len(HAND)))
    text = write_table1(tmp_path, Cell("synthetic", 60.0), success_rule=RULE)
    rows = _csv(tmp_path)
    single = rows["wins", "single"], rows["generations_mean", "single"]
    assert [r["ours"] for r in single] == ["1", "315"]
    assert [r["paper"] for r in single] == ["53", "312"]
    assert float(rows["generations_std", "single"]["ours"]) == pytest.approx(
        math.sqrt(500 / 3), rel=1e-5)
    assert float(rows["rate_ci_low", "single"]["ours"]) == pytest.approx(0.04559, abs=1e-5)
    assert rows["generations_collective", "allied"]["ours"] == "350"
    assert rows["generations_total", "allied"]["ours"] == "1000"
    assert float(rows["allied_gt_single_p", ""]["ours"]) == pytest.approx(
        _normal_tail(0.25 / math.sqrt(0.375 * 0.625 * 0.5)), rel=1e-5)
    assert float(rows["allied_gt_single_p", ""]["paper_computed"]) == pytest.approx(
        7.03427e-4, rel=1e-5)
    assert rows["allied_gt_single_p", ""]["paper"] == "p <= 7e-4"
    # collective share allied 350/1000 vs opposing 250/1000
    share_p = ztest_larger(350, 1000, 250, 1000)[1]
    assert float(rows["collective_allied_gt_opposing_p", ""]["ours"]) == pytest.approx(
        share_p, rel=1e-5)
    # opposing wins by side: the one won on the left and the one on the right
    assert [rows[f"wins_{s}", "opposing"]["ours"] for s in ("right", "left", "none")] == [
        "1", "1", "0"]
    assert "| single | ours | 1/4 | 0.25 [0.0456, 0.699] | 315 ± 12.9 | 0/1260 (0%) |" in text
    assert "1 right, 1 left, 0 none (of 2)" in text
    out = Cell("synthetic", 60.0).place(tmp_path)
    assert (out / "table1.md").read_text() == text
    assert (out / "table1.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_table1_bytes_do_not_depend_on_the_order_runs_were_made(tmp_path):
    order = list(range(len(HAND)))
    _write_hand(tmp_path / "a", order)
    random.Random(1).shuffle(order)
    _write_hand(tmp_path / "b", order)
    outputs = []
    for root in ("a", "b"):
        write_table1(tmp_path / root, Cell("synthetic", 60.0), success_rule=RULE,
                     out_dir=tmp_path / root)
        outputs.append({n: (tmp_path / root / n).read_bytes()
                        for n in ("table1.md", "table1.csv", "table1.png")})
    assert outputs[0] == outputs[1]


def test_table1_reports_a_corrupt_run_instead_of_counting_it(tmp_path):
    _write_hand(tmp_path, range(len(HAND)))
    path = Run(Cell("synthetic", 60.0), "allied", 2).place(tmp_path)
    (path / "models.parquet").write_bytes(b"garbage")
    with pytest.raises(store.StoreError, match=naming(path / "models.parquet")):
        write_table1(tmp_path, Cell("synthetic", 60.0), success_rule=RULE)


def test_table1_refuses_a_summary_no_run_makes(tmp_path):
    synthetic.write(tmp_path, CONFIG, condition="single", index=0, side="up")
    with pytest.raises(store.StoreError, match=naming("run 0", "'synthetic'", "side 'up'")):
        write_table1(tmp_path, Cell("synthetic", 60.0), success_rule=RULE)


def test_table1_without_runs_is_an_error(tmp_path):
    with pytest.raises(store.StoreError, match=naming(tmp_path)):
        write_table1(tmp_path, Cell("synthetic", 60.0), success_rule=RULE)


def test_a_partial_table_has_dashes_not_errors(tmp_path):
    synthetic.write(tmp_path, CONFIG, condition="single", index=0)
    text = write_table1(tmp_path, Cell("synthetic", 60.0), success_rule=RULE)
    assert "| allied | ours | 0/0 | - | - | 0/0 - |" in text


def test_sweep_over_cadences(tmp_path):
    for cadence in (30.0, 60.0, 7.5):
        config = CONFIG.replace(**{"clients.cadence_s": cadence})
        for condition in ("single", "allied", "opposing"):
            for index in range(3):
                synthetic.write(tmp_path, config, condition=condition, index=index)
    text = write_sweep(tmp_path, profile="synthetic")
    out = tmp_path / "synthetic"
    rows = list(csv.DictReader(io.StringIO((out / "sweep.csv").read_text())))
    assert [(r["cadence_s"], r["condition"]) for r in rows][::len(MEASURES)][:4] == [
        ("7.5", "single"), ("7.5", "allied"), ("7.5", "opposing"), ("30", "single")]
    assert len(rows) == 9 * len(MEASURES) and all(r["runs"] == "3" for r in rows)
    generations = {(r["cadence_s"], r["condition"]): r for r in rows
                   if r["measure"] == "generations"}
    expected = aggregate(results_tree.load_summaries(tmp_path, Cell("synthetic", 30.0)))
    assert generations["30", "single"]["mean"] == format(expected["single"].generations_mean,
                                                         ".6g")
    assert text.count("## ") == 4  # three conditions and the trends
    assert "training" not in text  # no run has the later columns: their rows are left out
    png = (out / "sweep.png").read_bytes()
    write_sweep(tmp_path, profile="synthetic", values=[60.0, 7.5, 30.0])
    assert (out / "sweep.png").read_bytes() == png
    with pytest.raises(store.StoreError, match="cadence 15 s"):
        write_sweep(tmp_path, profile="synthetic", values=[15.0])


def test_a_sweep_of_one_run_a_cadence_says_it_has_too_few_for_a_trend(tmp_path):
    for cadence in (30.0, 60.0):
        synthetic.write(tmp_path, CONFIG.replace(**{"clients.cadence_s": cadence}),
                        condition="single", index=0)
    text = write_sweep(tmp_path, profile="synthetic")
    assert "Too few runs for a trend: it needs two cadences with two runs or more." in text
    assert "## Trend" not in text


def test_table1_counts_only_the_first_runs_and_builds_from_results(tmp_path):
    _write_hand(tmp_path / "runs", range(len(HAND)))
    results = tmp_path / "results"
    for path in layout.run_dirs(tmp_path / "runs", Cell("synthetic", 60.0)):
        results_tree.save_summary(path, results)
    text = write_table1(tmp_path / "empty", Cell("synthetic", 60.0),
                        success_rule=RULE, results=results)
    out = Cell("synthetic", 60.0).place(results)
    assert (out / "table1.md").read_text() == text
    assert "| single | ours | 1/4 |" in text
    # an extra run beyond --runs does not count; the first two of each condition do
    synthetic.write(tmp_path / "runs", CONFIG, condition="single", index=7, success=True)
    text = write_table1(tmp_path / "runs", Cell("synthetic", 60.0),
                        success_rule=RULE, results=results, runs=2)
    assert "| single | ours | 1/2 |" in text and "| opposing | ours | 2/2 |" in text


def test_a_saved_result_is_kept_and_checked(tmp_path):
    _write_hand(tmp_path / "runs", range(2))
    first = layout.run_dirs(tmp_path / "runs", Cell("synthetic", 60.0))[0]
    saved = results_tree.save_summary(first, tmp_path / "results")
    assert saved.name == "seed=0000.parquet" and saved.parent.name == "single"
    before = saved.read_bytes()
    assert results_tree.save_summary(first, tmp_path / "results") == saved
    other = tmp_path / "other"
    synthetic.write(other, CONFIG, condition="single", index=0, generations=999)
    with pytest.raises(store.StoreError, match=naming(saved)):
        results_tree.save_summary(layout.run_dirs(other, Cell("synthetic", 60.0))[0],
                           tmp_path / "results")
    assert saved.read_bytes() == before
    moved = saved.with_name("seed=0005.parquet")
    saved.rename(moved)
    with pytest.raises(store.StoreError, match=naming(moved)):
        results_tree.read_result(moved)


def test_readings_and_the_alliedness_filter_in_table1(tmp_path):
    for index in range(7):  # 0 of 7 under the rule: the Wilson bound used to go negative
        synthetic.write(tmp_path, CONFIG, condition="allied", index=index, success=False,
                        readings={"any_step": index < 3}, shared=(2, int(index == 4)))
    synthetic.write(tmp_path, CONFIG, condition="opposing", index=0, success=False,
                    shared=(1, 3))
    text = write_table1(tmp_path, Cell("synthetic", 60.0), success_rule=RULE)
    assert "| allied | 86/300 | 3/7 | 0/7 | 0/7 | 1 | - | - |" in text
    assert "| opposing | 25/300 | 0/1 | 0/1 | 0/1 | 1 | - | - |" in text
    rows = _csv(tmp_path)
    assert rows["wins_any_step", "allied"]["ours"] == "3"
    assert float(rows["rate_ci_low", "allied"]["ours"]) == 0.0
    png = Cell("synthetic", 60.0).place(tmp_path) / "table1.png"
    assert png.read_bytes()[:4] == b"\x89PNG"


def test_importing_the_statistics_leaves_their_heavy_libraries_for_first_use():
    """scipy.stats, statsmodels and matplotlib (about 4 s) load when a test or figure needs them."""
    code = ("import sys, repro.stats.table1, repro.stats.sweep, repro.stats.measures, "
            "repro.stats.paired, repro.stats.figure5, repro.stats.topview, repro.learnability, "
            "repro.probe, repro.cli; "
            "print([m for m in ('scipy.stats', 'statsmodels', 'matplotlib') if m in sys.modules])")
    done = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True)
    assert done.stdout.strip() == "[]"
