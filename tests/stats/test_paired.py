"""The run-by-run comparison of two results roots (repro.stats.paired)."""

import numpy as np
import synthetic
from command_line import exit_code, refused

from repro import results_tree
from repro.config import load_profile
from repro.experiment import Cell
from repro.stats import paired

CONFIG = load_profile("paper").replace(name="synthetic")
OTHER = CONFIG.replace(**{"models.arithmetic": "libm"})


def save(root, config, condition, index, generations, any_step):
    path = synthetic.write(root / "runs", config, condition=condition, index=index,
                           generations=generations, readings={"any_step": any_step})
    results_tree.save_summary(path, root / "results")


def _profile(tmp_path):
    """A profile file of the synthetic runs' name (the paper's values)."""
    path = tmp_path / "synthetic.toml"
    path.write_text('extends = "paper"\nname = "synthetic"\n')
    return str(path)


def test_pairs_seeds_of_both_roots_and_tests_them(tmp_path, capsys):
    from scipy import stats

    a, b = tmp_path / "a", tmp_path / "b"
    left, right = [300, 290, 310, 305], [300, 280, 312, 300]
    for i, (ga, gb) in enumerate(zip(left, right, strict=True)):
        save(a, CONFIG, "single", i, ga, any_step=i < 3)
        save(b, OTHER, "single", i, gb, any_step=i < 1)
    save(a, CONFIG, "allied", 0, 250, any_step=True)  # no partner in b: left out
    save(b, OTHER, "single", 9, 299, any_step=True)  # no partner in a: left out
    text = paired.table(a / "results", b / "results", Cell("synthetic", 60.0))
    lines = text.splitlines()
    spread = [f"{np.mean(g):.1f} ± {np.std(g, ddof=1):.1f}" for g in (left, right)]
    assert len(lines) == 3 and lines[2].startswith(f"| single | 4 | {spread[0]} | {spread[1]} ")
    t, p = stats.ttest_rel(left, right)
    fisher = stats.fisher_exact([[3, 1], [1, 3]]).pvalue
    assert f"| {t:.2f} ({p:.2f}) | 1/4 | 3/4 / 1/4 ({fisher:.2f}) |" in lines[2]
    profile = _profile(tmp_path)
    assert exit_code(["paired", str(a / "results"), str(tmp_path / "none"),
                      "--profile", profile]) == 2
    refused(capsys, a / "results", tmp_path / "none", "'synthetic'")
    assert exit_code(["paired", str(a / "results"), str(b / "results"), "--profile", profile]) == 0
    assert capsys.readouterr().out.strip() == text


def test_a_root_that_mixes_configurations_is_refused(tmp_path, capsys):
    save(tmp_path, CONFIG, "single", 0, 300, any_step=True)
    save(tmp_path, OTHER, "single", 1, 300, any_step=True)
    results = str(tmp_path / "results")
    assert exit_code(["paired", results, str(tmp_path / "none"),
                      "--profile", _profile(tmp_path)]) == 2
    refused(capsys, "2 configurations", results)


def test_the_same_root_twice_is_refused_and_equal_pairs_have_no_t(tmp_path, capsys):
    for root in ("a", "b"):
        save(tmp_path / root, CONFIG, "single", 0, 300, any_step=True)
        save(tmp_path / root, CONFIG, "single", 1, 290, any_step=False)
    a = str(tmp_path / "a" / "results")
    assert exit_code(["paired", a, a + "/", "--profile", _profile(tmp_path)]) == 2
    assert refused(capsys, a).count(a) == 2  # both roots given, the same one
    text = paired.table(a, tmp_path / "b" / "results", Cell("synthetic", 60.0))
    assert "| - (every pair equal) | 2/2 |" in text and "nan" not in text
