import json
import re
from importlib import resources

import pytest
from command_line import naming

from repro.config import Config, ConfigError, from_dict, load_profile


def test_paper_profile_loads_and_has_canonical_json():
    config = load_profile("paper")
    assert isinstance(config, Config)
    assert config.physics.steps == 1000 and config.evolution.population == 30
    assert from_dict(json.loads(config.to_json())) == config
    assert config.sha256() == load_profile("paper").sha256()
    assert len(config.sha256()) == 64


PROFILES = sorted(p.name[:-5] for p in (resources.files("repro") / "profiles").iterdir()
                  if p.name.endswith(".toml"))


@pytest.mark.parametrize("name", PROFILES)
def test_every_profile_loads_and_each_line_names_its_source(name):
    assert load_profile(name).name == name
    text = (resources.files("repro") / "profiles" / f"{name}.toml").read_text()
    for line in text.splitlines():
        if re.match(r"^\s*[a-z_]+\s*=", line) and not line.startswith("extends"):
            assert re.search(r"#\s*(paper|code|ours|calibrated)", line), line


BASE = 'extends = "paper"\nname = "x"\n'  # a profile file that extends names itself


def _write(tmp_path, text):
    path = tmp_path / "p.toml"
    path.write_text(text)
    return path


def test_extends_overrides_one_field(tmp_path):
    path = _write(tmp_path, 'extends = "paper"\nname = "x"\n[clients]\ncadence_s = 30.0\n')
    config = load_profile(path)
    assert config.clients.cadence_s == 30.0 and config.name == "x"
    assert config.physics == load_profile("paper").physics
    assert config.sha256() != load_profile("paper").sha256()


@pytest.mark.parametrize("text, named", [  # the key and the value given ({path}: the file's)
    (BASE + '[clients]\ncadense_s = 3\n', ["'clients.cadense_s'"]),
    (BASE + '[clients]\ncadence_s = -1\n', ["clients.cadence_s", "-1"]),
    (BASE + '[clients]\ncadence_s = "x"\n', ["clients.cadence_s", "'x'"]),
    (BASE + '[evolution]\npopulation = 2.5\n', ["evolution.population", "2.5"]),
    (BASE + '[physics]\nlight_scale = "big"\n', ["physics.light_scale", "'big'"]),
    (BASE + '[physics]\nstart_xy = [1.0]\n', ["physics.start_xy", "[1.0]"]),
    (BASE + '[physics]\nmiddle_step = 5000\n', ["physics.middle_step", "5000"]),
    (BASE + '[clients]\nstop_on_barrier = 1\n', ["clients.stop_on_barrier", "1"]),
    ('name = "x"\n', ["'physics'"]),
    (BASE + '[clients]\ncadence_s = nan\n', ["clients.cadence_s", "nan"]),
    (BASE + '[clients]\ncadence_s = inf\n', ["clients.cadence_s", "inf"]),
    (BASE + '[clients]\ncadence_s = 1e300\n', ["clients.cadence_s", "1e+300"]),
    (BASE + '[run]\nduration_s = 1e12\n', ["run.duration_s", "1000000000000"]),
    (BASE + '[evolution]\nmutation_scale = inf\n', ["evolution.mutation_scale", "inf"]),
    (BASE + '[models]\nerror_failed = -inf\n', ["models.error_failed", "-inf"]),
    (BASE + '[physics]\nstart_xy = [0.0, nan]\n', ["physics.start_xy", "[0.0, nan]"]),
    (BASE + '[evolution]\npopulation = 100000000000\n',
     ["evolution.population", "100000000000"]),
    (BASE + '[physics]\nsteps = 1000000000\n', ["physics.steps", "1000000000"]),
    (BASE + '[models]\nhidden = 1000000000\n', ["models.hidden", "1000000000"]),
    (BASE + '[physics]\nbody_size = [1.0, 0.0, 0.1]\n',
     ["physics.body_size", "[1.0, 0.0, 0.1]"]),
    (BASE + '[physics]\nbody_size = [-1.0, 1.0, 0.1]\n',
     ["physics.body_size", "[-1.0, 1.0, 0.1]"]),
    (BASE + '[cost]\nevaluation_s = 0.0\nupdate_s = 0.0\nforward_s = 0.0\n',
     ["cost.evaluation_s", "cost.generation_s", "got 0 and 0"]),
    ('extends = "paper"\nname = "../../x"\n', ["name", "'../../x'"]),
    ('extends = "paper"\nname = ".."\n', ["name", "'..'"]),
    ('extends = "paper"\nname = "a/b"\n', ["name", "'a/b'"]),
    ('extends = "paper"\nname = ""\n', ["name", "''"]),
    ('extends = "paper"\nname = ".hidden"\n', ["name", "'.hidden'"]),
    ('extends = "nope"\n', ["'nope'"]),
    ('this is not toml', ["'{path}'"]),
])
def test_bad_profiles_name_the_key(tmp_path, text, named):
    path = _write(tmp_path, text)
    with pytest.raises(ConfigError, match=naming(*[n.format(path=path) for n in named])):
        load_profile(path)


def test_a_profile_that_is_not_utf8_is_one_error(tmp_path):
    path = tmp_path / "latin.toml"
    path.write_bytes('extends = "paper"\nname = "caf\u00e9"\n'.encode("latin-1"))
    with pytest.raises(ConfigError, match=naming(f"'{path}'")):
        load_profile(path)


def test_a_long_chain_of_extends_is_one_error(tmp_path):
    previous = "paper"
    for k in range(40):
        path = tmp_path / f"p{k}.toml"
        path.write_text(f'extends = "{previous}"\nname = "p{k}"\n')
        previous = str(path)
    assert load_profile(tmp_path / "p30.toml").name == "p30"  # 31 deep: fine
    with pytest.raises(ConfigError, match=naming(tmp_path / "p39.toml", 32)):
        load_profile(tmp_path / "p39.toml")


def test_replace_checks_keys_and_values():
    config = load_profile()
    assert config.replace(**{"run.duration_s": 60.0}).run.duration_s == 60.0
    with pytest.raises(ConfigError, match=naming("'run.nope'")):
        config.replace(**{"run.nope": 1})
    with pytest.raises(ConfigError, match=naming("run.duration_s", "0.0")):
        config.replace(**{"run.duration_s": 0.0})


@pytest.mark.parametrize("name", ["x", "", "../paper"])
def test_unknown_profile_name_lists_the_known(name):
    with pytest.raises(ConfigError, match=naming(repr(name), "paper")):  # and the known
        load_profile(name)


def test_replace_refuses_unsafe_names_and_infinite_values():
    config = load_profile()
    with pytest.raises(ConfigError, match=naming("name", "'../x'")):
        config.replace(name="../x")
    with pytest.raises(ConfigError, match=naming("run.duration_s", "inf")):
        config.replace(**{"run.duration_s": float("inf")})
    assert config.replace(name="study-1.b_2").name == "study-1.b_2"


def test_a_profile_path_that_is_not_a_file_says_so(tmp_path):
    (tmp_path / "dir.toml").mkdir()
    with pytest.raises(ConfigError, match=naming(f"'{tmp_path / 'dir.toml'}'")):
        load_profile(tmp_path / "dir.toml")
    with pytest.raises(ConfigError, match=naming(f"'{tmp_path / 'none.toml'}'")):
        load_profile(tmp_path / "none.toml")


def _own_name_refusals(source, changes):
    """What the Python API's and the command line's check of a name each say (None: allowed)."""
    from repro.cli.options import OWN_NAME
    from repro.config import OwnName

    base = load_profile(source)
    config = base.replace(**changes) if changes else base
    said = []
    for check in (OwnName(), OWN_NAME):
        try:
            check.check(source, base, config)
            said.append(None)
        except ConfigError as err:
            said.append(str(err))
    return said


@pytest.mark.parametrize(("changes", "refused"), [
    ({}, False), ({"evolution.population": 12}, True),
    ({"evolution.population": 12, "name": "code"}, True),
    ({"evolution.population": 12, "name": "mine"}, False)])
def test_a_changed_profile_needs_a_name_of_its_own_in_python_and_on_the_command_line(
        changes, refused):
    python, command_line = _own_name_refusals("paper", changes)
    assert (python is not None, command_line is not None) == (refused, refused)
    if refused:
        assert python.startswith("set ") and command_line.startswith("--set ")


def test_a_file_under_a_built_in_name_is_refused_in_python_and_on_the_command_line(tmp_path):
    borrowed = tmp_path / "borrowed.toml"
    borrowed.write_text('extends = "code"\nname = "code"\n[run]\nsuccess_window = 10\n')
    python, command_line = _own_name_refusals(str(borrowed), {})
    assert f"profile {borrowed} calls itself 'code'" in python
    assert f"profile file {borrowed} calls itself 'code'" in command_line
    assert _own_name_refusals("code", {}) == [None, None]  # the built-in itself
