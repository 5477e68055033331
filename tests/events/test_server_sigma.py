"""The server ranks every population with that population's own sigma (the sigma fix)."""


import numpy as np
import pyarrow as pa
import pytest
from testdata import QUICK

from repro.algo import afpo, diagnostics, score
from repro.algo.fitness import scaled_fitness
from repro.algo.surrogates import CRITERIA
from repro.config import load_profile
from repro.events import server as server_module
from repro.events import simulate
from repro.experiment import Run


def _fresh_sigma(server):
    """Sigma recomputed from scratch for the server's current population and models."""
    features = np.array([server.evaluated[int(c)][0].features for c in server.population.ids])
    scores = {n: score.model_scores(server.trained[n].params, features)
              for n in server.trained}
    errors = {n: server.trained[n].error for n in scores}
    sigma, _ = score.coordinate(scores=scores, errors=errors,
                                initial=server.config.score.initial, size=len(features))
    return sigma


@pytest.mark.parametrize("condition", ["single", "allied"])
def test_every_ranking_uses_the_sigma_of_the_population_it_ranks(condition, monkeypatch):
    checked = {"rankings": 0, "breedings": 0, "breedings_with_a_model": 0}
    original_ranked = server_module.Server.ranked_ids
    original_breed = afpo.next_generation

    def ranked(self, mask=None):
        assert np.array_equal(self.sigma, _fresh_sigma(self))
        checked["rankings"] += 1
        return original_ranked(self, mask)

    def breed(population, *, fitness: np.ndarray, rng, config, next_id):
        srv = servers[-1]
        assert population is srv.population
        fu = np.array([srv.evaluated[int(c)][1] for c in population.ids])
        expected = scaled_fitness(fu, _fresh_sigma(srv))
        assert np.array_equal(fitness, expected)
        checked["breedings"] += 1
        checked["breedings_with_a_model"] += bool(srv.trained)
        return original_breed(population, fitness=fitness, rng=rng, config=config,
                              next_id=next_id)

    servers = []
    original_init = server_module.Server.__init__

    def init(self, *args, **kwargs):
        original_init(self, *args, **kwargs)
        servers.append(self)

    monkeypatch.setattr(server_module.Server, "ranked_ids", ranked)
    monkeypatch.setattr(server_module.Server, "__init__", init)
    monkeypatch.setattr(server_module.afpo, "next_generation", breed)
    simulate(load_profile(QUICK), Run.of(load_profile(QUICK), condition, 1))
    assert checked["rankings"] > 10 and checked["breedings"] > 5
    # the first breeding comes after the first answer trained a model, and already uses it
    assert checked["breedings_with_a_model"] == checked["breedings"]


def test_sigma_from_another_population_is_refused():
    srv = server_module.Server.__new__(server_module.Server)
    srv.population = afpo.random_population(size=4, init_range=1.0,
                                            rng=np.random.default_rng(0), first_id=0)
    srv.sigma_ids = srv.population.ids + 1
    with pytest.raises(RuntimeError, match="another population"):
        srv._fitness()


def test_spearman_matches_a_direct_rank_computation():
    rng = np.random.default_rng(3)
    a, b = rng.normal(size=40), rng.normal(size=40)
    ra, rb = np.argsort(np.argsort(a)), np.argsort(np.argsort(b))
    assert diagnostics.spearman(a, b) == pytest.approx(np.corrcoef(ra, rb)[0, 1], abs=1e-12)
    assert diagnostics.spearman(a, 2 * a + 1) == pytest.approx(1.0)
    assert diagnostics.spearman([1, 1, 2, 2], [1, 2, 3, 4]) == pytest.approx(0.8944271909999)
    assert np.isnan(diagnostics.spearman(np.ones(5), b[:5]))


def test_pair_agreement_of_a_perfect_and_an_inverted_model():
    x = np.array([0.3, -1.0, 2.0, 0.5])
    q = 1.0 / (1.0 + np.exp(-(x[:, None] - x[None, :])))  # q[j, i] high when x_j > x_i
    assert diagnostics.pair_agreement(q, CRITERIA["rightmost"].margins_x(x)) == 1.0
    assert diagnostics.pair_agreement(q, CRITERIA["leftmost"].margins_x(x)) == 0.0
    assert diagnostics.pair_agreement(q.T, CRITERIA["rightmost"].margins_x(x)) == 0.0
    assert np.isnan(diagnostics.pair_agreement(q, CRITERIA["rightmost"].margins_x(np.zeros(4))))


def test_the_generations_log_holds_what_the_models_know():
    tables, _, _ = simulate(load_profile(QUICK), Run.of(load_profile(QUICK), "allied", 2))
    gens = tables["generations"].to_pydict()
    assert gens["agree_u0"][0] is None and gens["spearman_sigma_x"][0] is None  # no model yet
    later = [v for v in gens["agree_u0"] if v is not None]
    assert later and all(0.0 <= v <= 1.0 for v in later)
    assert all(-1.0 <= v <= 1.0 for v in gens["spearman_sigma_x"] if v is not None)
    summary = tables["summary"].to_pylist()[0]
    assert summary["agree_u0_median"] == pytest.approx(float(np.median(later)))
    assert summary["success"] == summary["success_final_each_generation"]


def test_oracle_scores_are_the_surrogates_own_shares():
    x = np.array([0.0, 2.0, -1.0, 2.0])
    np.testing.assert_array_equal(score.oracle_scores(CRITERIA["rightmost"].margins_x(x)),
                                  [0.375, 0.75, 0.125, 0.75])
    np.testing.assert_array_equal(score.oracle_scores(CRITERIA["leftmost"].margins_x(x)),
                                  [0.625, 0.25, 0.875, 0.25])


def test_an_oracle_run_ranks_the_population_as_its_surrogate_does():
    config = load_profile(QUICK).replace(**{"score.source": "oracle"})
    gens = simulate(config, Run.of(config, "single", 0))[0]["generations"].to_pydict()
    scored = [rho for rho, rule in zip(gens["spearman_sigma_x"], gens["rule"], strict=True)
              if rule == "u0"]
    assert scored and all(rho == pytest.approx(1.0) for rho in scored)


def test_a_constant_score_run_selects_by_fitness_alone_and_still_trains():
    config = load_profile(QUICK).replace(**{"score.source": "constant"})
    tables = simulate(config, Run.of(config, "allied", 0))[0]
    gens = tables["generations"].to_pydict()
    assert set(gens["rule"]) == {"none"}
    assert set(gens["best_sigma"]) == {config.score.initial}
    assert gens["best_fu"] == sorted(gens["best_fu"])  # a survivor is never lost to sigma
    assert tables["models"].num_rows > 0


def test_figure5_shows_what_the_models_know(tmp_path):
    from repro.stats import figure5

    tables, _, _ = simulate(load_profile(QUICK), Run.of(load_profile(QUICK), "allied", 2))
    path = tmp_path / "figure5.png"
    figure5.plot(tables["generations"], barrier_y=3.0, path=path, title="allied seed 2")
    assert path.read_bytes()[:4] == b"\x89PNG"
    values = figure5._series(tables["generations"], "agree_u0")
    assert np.isnan(values[0]) and np.isfinite(values).any()


def test_figure5_of_a_crowd_shows_each_users_model_among_the_rules(tmp_path):
    from repro.stats import figure5

    assert figure5.rules_of(["none", "u0", "coll"]) == figure5.RULES
    assert figure5.rules_of(["u3", "indiv"]) == ("none", "u0", "u1", "u2", "u3", "indiv", "coll")
    config = load_profile(QUICK).replace(**{"clients.users": 4, "name": "quick_crowd",
                                            "run.duration_s": 45.0})  # half a quick run
    generations = simulate(config, Run.of(config, "allied", 0))[0]["generations"]
    rules = generations.column("rule").to_pylist()
    assert "indiv" in rules  # a crowd's rule; and user 3's model alone, as with only her table:
    k = generations.schema.get_field_index("rule")
    alone = pa.array(["u3" if r == "none" else r for r in rules])
    path = tmp_path / "figure5.png"
    figure5.plot(generations.set_column(k, "rule", alone), barrier_y=3.0, path=path,
                 title="a crowd of four")
    assert path.read_bytes()[:4] == b"\x89PNG"
