"""Bad input and faults, round three: files no check reads, tables given to --set, studies
that trace back. Each case gets a correct result, or one line and exit status 2."""

import numpy as np
import pytest
from command_line import exit_code
from conftest import QUICK

from repro.config import load_profile
from repro.experiment import Run


@pytest.mark.parametrize("timing", ['{"cpu_s": Infinity}', '{"cpu_s": NaN}', "garbage",
                                    '{"cpu_s": -5}', '{"cpu_s": "fast"}'])
def test_a_timing_file_edited_by_hand_does_not_stop_a_batch(timing, tmp_path, capsys):
    root = tmp_path / "runs"
    argv = ["--profile", str(QUICK), "--root", str(root)]
    assert exit_code(["run", "--condition", "single", "--seed", "0", *argv]) == 0
    (Run.of(load_profile(QUICK), "single", 0).path(root) / "timing.json").write_text(timing)
    capsys.readouterr()
    assert exit_code(["table1", "--conditions", "single", "--runs", "2", "--workers", "1",
                      *argv]) == 0
    err = capsys.readouterr().err
    assert "1 runs to do" in err and "rough, from a physics probe" in err, err


@pytest.mark.parametrize("text", ["physics={steps=150, middle_step=75}",
                                  "physics={steps=150},physics.middle_step=75",
                                  "physics.steps=150, physics.middle_step=75"])
def test_a_table_given_to_set_merges_into_the_profile_key_by_key(text):
    import argparse

    from repro.cli.options import config_of

    args = argparse.Namespace(profile=str(QUICK), set=[text], writes=False)
    expected = load_profile(QUICK).replace(**{"physics.steps": 150, "physics.middle_step": 75})
    assert config_of(args) == expected


def test_a_comma_inside_quotes_is_part_of_the_value():
    from repro.cli.options import overrides

    assert overrides('run.success_rule="any_step",name="a, b=c"') == {
        "run.success_rule": "any_step", "name": "a, b=c"}


def test_calibration_runs_that_make_no_generation_are_one_line(capsys):
    assert exit_code(["calibrate", "--profile", str(QUICK), "--set", "run.duration_s=0.1",
                      "--runs", "1", "--rounds", "1", "--workers", "1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1] == ("repro: error: the single calibration runs made no generation in 0.1 s: "
                       "there is nothing to fit"), err


def test_a_study_named_to_the_benchmarks_package_is_one_line(capsys):
    from benchmarks.__main__ import main

    with pytest.raises(SystemExit) as stop:
        main(["heritability"])
    assert stop.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].endswith("heritability is not one of make bench's benchmarks; a study runs "
                            "as python -m benchmarks.heritability (see its --help)")


def test_the_ode_pair_without_libode_is_one_line(monkeypatch, capsys):
    from benchmarks import ode_pair

    monkeypatch.setattr(ode_pair, "MISSING", "the ODE library is not installed: make ode")
    assert ode_pair.main([]) == 2
    assert capsys.readouterr().err == "ode_pair: the ODE library is not installed: make ode\n"


def test_the_probe_of_robots_that_all_end_alike_warns_of_nothing_and_shows_no_nan(capsys):
    import warnings

    from repro import probe

    rng = np.random.default_rng(0)
    features, same = rng.normal(size=(20, 6)), np.zeros(20)  # e.g. motors without force
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        value = probe.pairwise_accuracy(features, same, np.arange(20) % 5, rng,
                                        quadratic=False)
    assert np.isnan(value) and probe._cell(value) == "-"


@pytest.mark.parametrize("change", [["--duration", "60"], "file"])
def test_a_run_beside_runs_of_another_configuration_of_its_name_is_refused(change, tmp_path,
                                                                            capsys):
    root = tmp_path / "runs"
    argv = ["run", "--condition", "single", "--root", str(root)]
    assert exit_code([*argv, "--seed", "0", "--profile", str(QUICK), "--duration", "25"]) == 0
    if change == "file":  # a profile file under the quick profile's name, other physics
        other = tmp_path / "mine.toml"
        other.write_text(f'extends = "{QUICK}"\nname = "quick"\n[physics]\nmotor_force = 1.0\n')
        change = ["--profile", str(other), "--duration", "25"]
    else:
        change = ["--profile", str(QUICK), *change]
    capsys.readouterr()
    assert exit_code([*argv, "--seed", "1", *change]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "was made by another configuration of profile quick" in err
    assert not Run.of(load_profile(QUICK), "single", 1).path(root).exists()
