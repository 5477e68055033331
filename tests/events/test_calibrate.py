import tomllib

import pytest
from command_line import exit_code
from testdata import QUICK

from repro.config import load_profile
from repro.events import calibrate
from repro.events.costs import CostModel, network_scale

MEANS = {"single": {"generations": 300.0, "evaluations": 9000.0, "updates": 2e6,
                    "scoring": 3e5, "checks": 1e4},
         "allied": {"generations": 250.0, "evaluations": 7500.0, "updates": 2e7,
                    "scoring": 5e5, "checks": 1e5}}


@pytest.mark.parametrize("profile", ["paper", "code_pose"])
def test_the_solution_gives_each_condition_its_target_generations(profile):
    config = load_profile(profile)
    e, u, f = calibrate.solve(MEANS, config=config)
    assert f == pytest.approx(u * config.cost.forward_s / config.cost.update_s)
    costs = CostModel(config.replace(**{"cost.evaluation_s": e, "cost.update_s": u,
                                        "cost.forward_s": f}).cost,
                      network_scale(config.models))
    for condition, target in calibrate.TARGETS.items():
        m = MEANS[condition]
        forwards = m["checks"] + target * m["scoring"] / m["generations"]
        per_gen_us = e * m["evaluations"] / m["generations"] * 1e6 + costs.generation()
        spent_us = (target * per_gen_us
                    + costs.training(round(m["updates"])) + costs.scoring(round(forwards)))
        assert spent_us == pytest.approx(config.run.duration_s * 1e6, rel=1e-6)


def test_no_positive_cost_model_is_an_error():
    means = {c: dict(m) for c, m in MEANS.items()}
    means["allied"]["updates"] = 0.0  # allied then needs fewer generations for the same cost
    with pytest.raises(ValueError, match="no positive cost model"):
        calibrate.solve(means, config=load_profile("paper"))


@pytest.mark.slow
def test_calibrate_prints_a_cost_table_the_same_from_any_workers_or_jobs(capsys):
    printed = []
    for workers, jobs in (("1", "1"), ("2", "1"), ("1", "2")):
        assert exit_code(["calibrate", "--profile", str(QUICK), "--runs", "1", "--rounds", "1",
                          "--workers", workers, "--jobs", jobs]) == 0
        out, err = capsys.readouterr()
        printed.append(out)
        done = [line.split(",")[0] for line in err.splitlines() if "runs done" in line]
        assert done == ["calibration round 1/1: 1/2 runs done",
                        "calibration round 1/1: 2/2 runs done"]  # a line per run in a log
    assert printed[0] == printed[1] == printed[2]
    cost = tomllib.loads(printed[0][printed[0].index("[cost]"):])["cost"]
    assert cost["evaluation_s"] > 0 and cost["update_s"] > 0 and cost["forward_s"] > 0
