import numpy as np
from command_line import exit_code, refused
from testdata import QUICK as QUICK_PATH

from repro import store
from repro.config import load_profile
from repro.events import simulate
from repro.experiment import Cell, Run
from repro.stats import persistence

QUICK = str(QUICK_PATH)


def test_persistence_counts_shares_the_last_window_and_the_longest_streak():
    above = np.array([0, 2, 1, 1, 1, 0, 1, 3, 1, 1])
    ended = np.array([0, 1, 1, 0, 1, 0, 1, 1, 1, 1])
    p = persistence.persistence(above, ended, window=3)
    assert p == persistence.Persistence(generations=10, above_share=0.8, ended_share=0.7,
                                        ended_last=3, longest_streak=4)
    assert persistence.persistence(above, 0 * ended, window=3).longest_streak == 0


def test_a_run_of_no_generation_has_no_share_and_no_warning(recwarn):
    p = persistence.persistence(np.array([]), np.array([]), window=20)
    assert (p.generations, p.ended_last, p.longest_streak) == (0, 0, 0)
    assert np.isnan(p.above_share) and np.isnan(p.ended_share)
    assert not recwarn.list  # were numpy's "Mean of empty slice", on stderr


def test_the_table_reads_stored_runs_and_refuses_an_empty_root(tmp_path, capsys):
    config = load_profile(QUICK)
    run = Run.of(config, "single", 0).place(tmp_path)
    tables, provenance, timing = simulate(config, Run.of(config, "single", 0))
    store.write_run(run, tables, provenance=provenance, timing=timing)
    gens = tables["generations"]
    expected = persistence.persistence(gens["above_barrier"].to_numpy(),
                                       gens["ended_above"].to_numpy(), window=20)
    assert persistence.run_persistence(run, window=20) == expected
    text = persistence.table(tmp_path, Cell.of(config), window=20)
    assert text.splitlines()[2].startswith("| single | 1 | ")
    assert exit_code(["persistence", str(tmp_path / "none"), "--profile", QUICK]) == 2
    refused(capsys, tmp_path / "none", "'quick'")
    assert exit_code(["persistence", str(tmp_path), "--profile", QUICK]) == 0
    assert "| single | 1 | " in capsys.readouterr().out


def _ending(generation, *, kept=0, nearest=True, fu=0.8, sigma=0.5, rival_fu=0.7,
            rival_sigma=0.6, rival_ended=False):
    return dict(generation=generation, holder_id=1, holder_fu=fu, holder_sigma=sigma,
                holder_age=3, dominators=int(nearest), dominators_ended=int(rival_ended),
                nearest_id=2 if nearest else None, nearest_fu=rival_fu if nearest else None,
                nearest_sigma=rival_sigma if nearest else None, nearest_age=1 if nearest else None,
                nearest_ended=rival_ended if nearest else None, holders_kept=kept)


def test_streak_ends_are_the_last_holders_removals_and_say_what_beat_them():
    ended = np.array([0, 1, 1, 0, 2, 0, 1])  # streaks end after generations 2 and 4
    endings = [_ending(1, kept=1),  # inside a streak: another holder stayed
               _ending(2),  # lower fu, higher sigma: the score beat it
               _ending(4, rival_fu=0.9, rival_ended=True),  # a fitter rival, past the line too
               _ending(4, nearest=False),  # nothing dominated it
               _ending(6)]  # the last generation: no next one to tell
    ends = persistence.streak_ends(ended, endings)
    assert [e.by for e in ends] == ["sigma", "fu", "none"]
    assert np.isclose(ends[0].fu_gap, -0.1) and np.isclose(ends[0].sigma_gap, 0.1)
    assert ends[1].dominator_ended and not ends[0].dominator_ended
    assert np.isnan(ends[2].fu_gap)


def test_runs_without_endings_give_no_endings_table(tmp_path):
    config = load_profile(QUICK)
    run = Run.of(config, "single", 1).place(tmp_path)
    tables, provenance, timing = simulate(config, Run.of(config, "single", 1))
    store.write_run(run, tables, provenance=provenance, timing=timing)
    assert persistence.run_streak_ends(run) is None
    assert persistence.endings_table(tmp_path, Cell.of(config)) is None


def test_learning_says_how_the_models_fit_and_refuses_an_empty_root(tmp_path, capsys):
    from repro.stats import learning

    config = load_profile(QUICK)
    run = Run.of(config, "allied", 2).place(tmp_path)
    tables, provenance, timing = simulate(config, Run.of(config, "allied", 2))
    store.write_run(run, tables, provenance=provenance, timing=timing)
    models = tables["models"].to_pylist()
    text = learning.table(tmp_path, Cell.of(config))
    row = text.splitlines()[2]
    success = np.mean([m["success"] for m in models])
    assert row.startswith(f"| allied | 1 | {len(models)} | {success:.0%} | ")
    agree = tables["summary"].to_pylist()[0]["agree_u0_median"]
    assert row.endswith(f"| {agree:.2f} |")
    assert exit_code(["learning", str(tmp_path / "none"), "--profile", QUICK]) == 2
    refused(capsys, tmp_path / "none", "'quick'")
