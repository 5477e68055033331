import numpy as np

from repro import store
from repro.config import load_profile
from repro.events import simulate
from repro.stats import persistence

QUICK = "tests/data/quick.toml"


def test_persistence_counts_shares_the_last_window_and_the_longest_streak():
    above = np.array([0, 2, 1, 1, 1, 0, 1, 3, 1, 1])
    ended = np.array([0, 1, 1, 0, 1, 0, 1, 1, 1, 1])
    p = persistence.persistence(above, ended, window=3)
    assert p == persistence.Persistence(generations=10, above_share=0.8, ended_share=0.7,
                                        ended_last=3, longest_streak=4)
    assert persistence.persistence(above, 0 * ended, window=3).longest_streak == 0


def test_the_table_reads_stored_runs_and_refuses_an_empty_root(tmp_path, capsys):
    config = load_profile(QUICK)
    run = store.run_dir(tmp_path, profile=config.name, cadence_s=config.clients.cadence_s,
                        condition="single", index=0)
    tables, provenance, timing = simulate(config, condition="single", index=0)
    store.write_run(run, tables, provenance=provenance, timing=timing)
    gens = tables["generations"]
    expected = persistence.persistence(gens["above_barrier"].to_numpy(),
                                       gens["ended_above"].to_numpy(), window=20)
    assert persistence.run_persistence(run, window=20) == expected
    text = persistence.table(tmp_path, profile=config.name,
                             cadence_s=config.clients.cadence_s, window=20)
    assert text.splitlines()[2].startswith("| single | 1 | ")
    assert persistence.main([str(tmp_path / "none"), "quick", "10"]) == 2
    assert "no runs of profile 'quick'" in capsys.readouterr().err
