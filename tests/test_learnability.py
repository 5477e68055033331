"""repro learnability: the offline learning curve, its files, its cache, its determinism."""

import numpy as np
import pytest
from command_line import exit_code
from testdata import QUICK

from repro import learnability
from repro.config import load_profile
from repro.experiment import Run


@pytest.mark.slow
def test_the_curve_is_written_whole_and_remade_the_same_from_its_cache(tmp_path, capsys):
    argv = ["learnability", "--profile", str(QUICK), "--runs", "1", "--every", "10",
            "--sizes", "2,4", "--features", "paper,pose", "--root", str(tmp_path), "--jobs", "1"]
    assert exit_code(argv + ["--out", str(tmp_path / "a")]) == 0
    first = capsys.readouterr()
    assert "populations of run 1 of 1" in first.err
    assert first.out.splitlines()[:2] == ["| features | n = 2 | n = 4 |", "|---|---|---|"]
    assert exit_code(argv + ["--out", str(tmp_path / "b")]) == 0
    assert "populations of run" not in capsys.readouterr().err  # read from the cache
    for name in ("curve.md", "curve.csv", "curve.png"):
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes()
    assert exit_code(argv + ["--out", str(tmp_path / "a")]) == 2  # no --force


def test_a_table_is_built_as_the_server_shows_and_answers(tmp_path):
    config = load_profile(QUICK)
    pops = learnability.populations(config, Run.of(config, "single", 0), ("pose",))
    g = len(pops.ranked) - 1
    ids = learnability.table_ids(pops, g, 4)
    assert len(set(ids)) == 4
    assert ids[-1] == pops.ranked[g][0]  # at g itself: that generation's fittest
    path = tmp_path / "p.npz"
    learnability.save(pops, path)
    again = learnability.load(path)
    assert np.array_equal(again.ranked, pops.ranked) and np.array_equal(again.seen["pose"],
                                                                         pops.seen["pose"])
    value = learnability.agreement(pops, g, 4, "pose", config, strategy="rightmost",
                                   rng=np.random.default_rng(0))
    assert 0.0 <= value <= 1.0
