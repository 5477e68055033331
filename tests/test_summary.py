"""A run's summary (repro.summary): its measures, its check, summaries older than its columns."""

import numpy as np
import pyarrow as pa
import pytest
import synthetic

from repro import store, summary
from repro.config import load_profile


def _generations(above, ended):
    return pa.table({"above_barrier": above, "ended_above": ended})


def test_the_three_readings_of_a_win():
    window = 3
    read = summary.success_readings
    assert read(_generations([0, 0, 1, 0, 0], [0] * 5), window=window) == {
        "any_step": True, "each_generation": False, "final_each_generation": False}
    assert read(_generations([0, 2, 1, 1], [0, 0, 1, 0]), window=window) == {
        "any_step": True, "each_generation": True, "final_each_generation": False}
    assert read(_generations([1, 1, 1], [1, 2, 1]), window=window) == {
        "any_step": True, "each_generation": True, "final_each_generation": True}
    assert read(_generations([1, 1], [1, 1]), window=window)["final_each_generation"] is False


def test_shared_pairs_count_agreements_either_way_round():
    prefs = pa.table({"user": [0, 1, 0, 1, 1], "new_id": [5, 7, 3, 5, 9],
                      "against_id": [7, 5, 4, 3, 8], "winner_id": [5, 5, 3, 3, 9]})
    # (5, 7): both chose 5; (3, 5) and (3, 4), (8, 9) were seen by one user only
    assert summary.shared_pairs(prefs) == (1, 0)
    prefs = pa.table({"user": [0, 1], "new_id": [5, 7], "against_id": [7, 5],
                      "winner_id": [5, 7]})
    assert summary.shared_pairs(prefs) == (0, 1)


def test_the_longest_streak_of_generations_past_the_line():
    assert [summary.longest_streak(np.array(f, dtype=bool)) for f in
            ([], [0, 0], [1], [1, 1, 0, 1, 1, 1, 0], [0, 1, 1, 1])] == [0, 0, 1, 3, 3]


def test_a_summary_row_with_nulls_or_unknown_values_is_refused():
    row = synthetic.summary(profile="p", condition="single", cadence_s=60, index=0,
                            success=False, generations=5).to_pylist()[0]
    summary.check(row)
    summary.check(row | {"agree_u0_median": None})  # nullable: no model in the run
    for change, message in [({"preferences": None}, r"nulls in \['preferences'\]"),
                            ({"condition": "both"}, "condition 'both'"),
                            ({"side": "up"}, "side 'up'")]:
        with pytest.raises(ValueError, match=message):
            summary.check(row | change)


def test_a_summary_saved_before_the_later_columns_reads_them_as_null(tmp_path):
    config = load_profile("paper").replace(name="synthetic")
    path = synthetic.write(tmp_path, config, condition="single", index=0, training_share=0.5,
                           ended_share=0.25, longest_streak=3)
    fuller = store.read_summary(path)
    synthetic.as_older(path / "summary.parquet")
    older = store.read_summary(path)
    later = summary.VERSIONS.added(1)
    assert all(older[name] is None for name in later) and summary.older(older)
    assert summary.missing(older) == later == ("training_share", "ended_share", "longest_streak")
    assert older == {**fuller, **dict.fromkeys(later)} and not summary.older(fuller)
    assert store.read_run(path)["summary"].schema.names == list(summary.SCHEMA.names)
