"""Every parameter of an experiment, as frozen dataclasses loaded from a TOML profile.

A profile (``repro/profiles/<name>.toml``) names every field; each line says in a comment where
its value comes from. A profile may start from another with ``extends = "paper"`` and then
override single fields; a profile file that does must say its own ``name``, the name its runs go
under. Unknown keys, missing keys, wrong types and out-of-range values raise
:class:`ConfigError` naming the key. A loaded :class:`Config` has one canonical JSON form and its
sha256, which the outputs record as provenance.

Study switches (:func:`_switch`) are the one kind of optional field: each has the default
that every run before it used, a profile may leave it out, and the canonical JSON leaves it out
at its default, so adding a switch changes no existing configuration's identity (its sha256,
its recorded provenance, the runs stored under it).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import re
import reprlib
import tomllib
import typing
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from repro import kinds
from repro.errors import ReproError

PROFILE_DIR = resources.files("repro") / "profiles"
MAX_COUNT = 10**9  # the bound of every whole-number field without a bound of its own
# What a run may allocate: the sizes are bounded so that its largest arrays (an evaluation's
# T x 22 record, a model's N x N x 12 pair inputs, its hidden weights) stay within about 1 GB.
MAX_STEPS, MAX_POPULATION, MAX_HIDDEN = 100_000, 1_000, 1_024
MAX_FEATURE_STEPS = 64  # the most steps a series of user-model features may take
FEATURE_SETS = kinds.FEATURE_SETS.names  # every choice of a kind is its registry's names
MAX_USERS = 8  # the most users a condition may have
MAX_WEIGHT = 1e3  # init ranges, mutation scale, learning rate: far past use, finite weights
MAX_EXTENDS = 32  # the longest chain of ``extends`` a profile may have
MAX_SECONDS = 1e9  # every ``*_s`` field: virtual microseconds stay far inside int64
_SAFE_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,63}")


class ConfigError(ReproError, ValueError):
    """A profile or an override is malformed; the message names the key."""


def check_name(name: object, what: str = "name") -> str:
    """Return ``name`` if it is a safe path part (letters, digits, ``_.-``), else raise.

    Raises:
        ConfigError: not a string, empty, longer than 64, ``..`` or with ``/`` and the like.

    """
    if not isinstance(name, str) or not _SAFE_NAME.fullmatch(name) or set(name) == {"."}:
        raise ConfigError(f"{what} must be 1-64 letters, digits, '_', '.' or '-' (not "
                          f"starting with '.', '_' or '-'), got {name!r}")
    return name


def _spec(*, lo: float | None = None, hi: float | None = None, choices: tuple = (),
          length: int | None = None) -> Any:
    """A required dataclass field with its allowed range, choices or list length."""
    return field(metadata={"lo": lo, "hi": hi, "choices": choices, "length": length})


def _switch(default: Any, *, lo: float | None = None, hi: float | None = None,
            choices: tuple = ()) -> Any:
    """A study switch: optional, ``default`` being what runs did before the switch existed."""
    return field(default=default, metadata={"lo": lo, "hi": hi, "choices": choices,
                                            "length": None, "switch": True})


def _canonical(value: Any) -> Any:
    """A config section as plain data, switches at their default left out."""
    if not dataclasses.is_dataclass(value):
        return value
    return {f.name: _canonical(getattr(value, f.name)) for f in dataclasses.fields(value)
            if not (f.metadata.get("switch") and getattr(value, f.name) == f.default)}


@dataclass(frozen=True)
class PhysicsConfig:
    """The PyBullet world, the robot, its sensors and its controller (paper 3.2)."""

    steps: int = _spec(lo=2, hi=MAX_STEPS)
    middle_step: int = _spec(lo=0)
    dt: float = _spec(lo=1e-4, hi=1.0)
    gravity: float = _spec(lo=-100.0, hi=0.0)
    solver_iterations: int = _spec(lo=1, hi=1000)
    friction: float = _spec(lo=0.0)
    damping: float = _spec(lo=0.0)
    touch_tolerance: float = _spec(lo=0.0)
    body_size: tuple[float, ...] = _spec(length=3, lo=1e-3)
    body_mass: float = _spec(lo=1e-6)
    leg_radius: float = _spec(lo=1e-3)
    leg_length: float = _spec(lo=1e-3)
    leg_mass: float = _spec(lo=1e-6)
    motor_force: float = _spec(lo=0.0)
    motor_range_deg: float = _spec(lo=0.0, hi=180.0)
    position_gain: float = _spec(lo=0.0, hi=1.0)
    light_position: tuple[float, ...] = _spec(length=3)
    light_size: float = _spec(lo=0.0)
    light_scale: str = _spec(choices=("unit", "signed"))
    light_range: float = _spec(lo=1e-3)
    start_xy: tuple[float, ...] = _spec(length=2)
    goal_xy: tuple[float, ...] = _spec(length=2)
    barrier_y: float = _spec()
    barrier_width: float = _spec(lo=0.0)
    barrier_height: float = _spec(lo=0.0)
    barrier_thickness: float = _spec(lo=1e-3)
    compass: str = _switch("heading", choices=("heading", "parts_1_2_x", "parts_4_3_x",
                                               "parts_4_1_y", "parts_3_2_y"))
    engine: str = _switch("pybullet", choices=kinds.ENGINES.names)
    controller_pi: float = _switch(math.pi, lo=3.0, hi=3.3)


@dataclass(frozen=True)
class FitnessConfig:
    """Unscaled fitness fu, equation (2), and how selection uses it (paper 3.3.1)."""

    divisor: float = _spec(lo=1e-9)
    raw_decimals: int = _spec(lo=-1, hi=15)


@dataclass(frozen=True)
class EvolutionConfig:
    """Age-Fitness Pareto Optimization (paper 3.3.1)."""

    population: int = _spec(lo=2, hi=MAX_POPULATION)
    init_range: float = _spec(lo=0.0, hi=MAX_WEIGHT)
    mutation_scale: float = _spec(lo=0.0, hi=MAX_WEIGHT)
    weight_decimals: int = _switch(-1, lo=-1, hi=15)


@dataclass(frozen=True)
class ModelConfig:
    """The 12-12-1 user models and their training (paper 3.3.3)."""

    hidden: int = _spec(lo=1, hi=MAX_HIDDEN)
    learning_rate: float = _spec(lo=0.0, hi=MAX_WEIGHT)
    momentum: float = _spec(lo=0.0, hi=1.0)
    init_range: float = _spec(lo=0.0, hi=MAX_WEIGHT)
    sweep_factor: float = _spec(lo=0.0)
    sweep_rule: str = _spec(choices=("paper", "code"))
    min_sweeps: int = _spec(lo=1)
    diagonal: str = _spec(choices=("skip", "half"))
    error_failed: float = _spec()
    error_one_table: float = _spec()
    error_two_tables: float = _spec()
    arithmetic: str = _switch("libm", choices=kinds.ARITHMETICS.names)
    validation: str = _switch("none", choices=("none", "half"))
    # When the collective model is trained: "always", after every answered insertion of a
    # two-user run, on every table of 2 or more controllers in user order (every run before the
    # switch); "all_ready", only once every user has a model, the answering user's table first
    # (the original at 289e371, taus.cpp TAUS::storePref).
    collective: str = _switch("always", choices=("always", "all_ready"))
    # Where a network's initial weights come from: "stream", the run's models stream; or
    # "clock_second", a stream of the run's seed and the virtual second the training starts in,
    # so two networks made in the same second start alike (the original's CBackProp calls
    # srand(time(NULL)) before drawing its weights, BackProp.cpp at 289e371).
    init_seed: str = _switch("stream", choices=("stream", "clock_second"))
    features: str = _switch("paper", choices=FEATURE_SETS)
    feature_steps: int = _switch(4, lo=1, hi=MAX_FEATURE_STEPS)


@dataclass(frozen=True)
class ScoreConfig:
    """The coordinated score sigma (paper 3.3.4)."""

    initial: float = _spec(lo=0.0, hi=1.0)
    source: str = _switch("models", choices=kinds.SCORE_SOURCES.names)
    oracle_scale_m: float = _switch(0.5, lo=1e-6, hi=100.0)


@dataclass(frozen=True)
class ClientConfig:
    """The surrogate users' clients (paper 3.4, 3.4.1)."""

    cadence_s: float = _spec(lo=1e-3)
    second_client_delay_s: float = _spec(lo=0.0)
    stop_on_barrier: bool = _spec()
    judge_steps: int = _switch(0, lo=0)
    newcomer: str = _switch("fittest", choices=("fittest", "previous_sort"))
    # Who the users are and how they answer (repro.algo.teachers, repro.events.clients): the
    # defaults are the paper's users, two in a two-user condition, each exact and punctual.
    users: int = _switch(2, lo=2, hi=MAX_USERS)  # users of the allied and opposing conditions
    opposing_users: int = _switch(1, lo=0)  # of them, leftmost ones in the opposing condition
    teacher: str = _switch("exact", choices=kinds.TEACHERS.names)
    teacher_beta: float = _switch(10.0, lo=1e-6, hi=1e6)  # stochastic: rationality, per metre
    teacher_epsilon: float = _switch(0.0, lo=0.0, hi=1.0)  # mistake: chance of a flipped answer
    teacher_threshold_m: float = _switch(0.05, lo=0.0, hi=100.0)  # skip, equal: |dx| below it
    timing: str = _switch("fixed", choices=kinds.TIMINGS.names)  # time between pair and answer
    timing_cv: float = _switch(1.0, lo=0.0, hi=10.0)  # lognormal: its coefficient of variation
    leave_s: float = _switch(0.0, lo=0.0)  # when each user leaves; 0: she stays to the end


@dataclass(frozen=True)
class RunConfig:
    """One run of the server and how it is judged (paper 3.4.1)."""

    duration_s: float = _spec(lo=1e-3)
    success_window: int = _spec(lo=1)
    success_rule: str = _spec(choices=("any_step", "each_generation", "final_each_generation"))
    log_endings: bool = _switch(False)


@dataclass(frozen=True)
class CostConfig:
    """Virtual seconds charged for the server's work; calibrated by ``repro calibrate``."""

    evaluation_s: float = _spec(lo=0.0)
    update_s: float = _spec(lo=0.0)
    forward_s: float = _spec(lo=0.0)
    generation_s: float = _spec(lo=0.0)
    calibration: str = _spec()


@dataclass(frozen=True)
class Config:
    """A whole profile: one frozen value per parameter of the experiment."""

    name: str = _spec()
    physics: PhysicsConfig = _spec()
    fitness: FitnessConfig = _spec()
    evolution: EvolutionConfig = _spec()
    models: ModelConfig = _spec()
    score: ScoreConfig = _spec()
    clients: ClientConfig = _spec()
    run: RunConfig = _spec()
    cost: CostConfig = _spec()

    def to_json(self) -> str:
        """The canonical JSON form: sorted keys, no whitespace, switches at default left out."""
        return json.dumps(_canonical(self), sort_keys=True, separators=(",", ":"))

    def sha256(self) -> str:
        """The sha256 of :meth:`to_json`."""
        return hashlib.sha256(self.to_json().encode()).hexdigest()

    def replace(self, **overrides: Any) -> Config:
        """A copy with dotted-key overrides, e.g. ``replace(**{"clients.cadence_s": 30})``."""
        data = dataclasses.asdict(self)
        for key, value in overrides.items():
            section, _, name = key.rpartition(".")
            target = data.get(section) if section else data
            if not isinstance(target, dict) or name not in target:
                raise ConfigError(f"unknown config key {key!r}")
            target[name] = value
        return from_dict(data)


def _check_value(cls: type, f: dataclasses.Field, value: Any, key: str) -> Any:
    """Coerce and range-check one TOML value for field ``f``."""
    hint = typing.get_type_hints(cls)[f.name]
    meta = f.metadata
    if typing.get_origin(hint) is tuple:
        if not isinstance(value, list | tuple) or not all(
            isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
            for v in value
        ):
            raise ConfigError(f"{key} must be a list of finite numbers, got {value!r}")
        if meta["length"] is not None and len(value) != meta["length"]:
            raise ConfigError(f"{key} must have {meta['length']} numbers, got {list(value)!r}")
        if meta["lo"] is not None and min(value) < meta["lo"]:
            raise ConfigError(f"{key} must hold numbers >= {meta['lo']}, got {list(value)!r}")
        return tuple(float(v) for v in value)
    if hint is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{key} must be true or false, got {value!r}")
        return value
    if hint is str:
        if not isinstance(value, str):
            raise ConfigError(f"{key} must be a string, got {value!r}")
        if meta["choices"] and value not in meta["choices"]:
            raise ConfigError(f"{key} must be one of {', '.join(meta['choices'])}; got {value!r}")
        return check_name(value, key) if key == "name" else value
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ConfigError(f"{key} must be a number, got {value!r}")
    if not math.isfinite(value):
        raise ConfigError(f"{key} must be a finite number, got {value!r}")
    hi = meta["hi"]
    if hint is int:
        if value != int(value):
            raise ConfigError(f"{key} must be a whole number, got {value!r}")
        value = int(value)
        hi = MAX_COUNT if hi is None else hi
    else:
        value = float(value)
        if f.name.endswith("_s"):
            hi = MAX_SECONDS if hi is None else min(hi, MAX_SECONDS)
    if meta["lo"] is not None and value < meta["lo"]:
        raise ConfigError(f"{key} must be >= {meta['lo']}, got {value!r}")
    if hi is not None and value > hi:
        raise ConfigError(f"{key} must be <= {hi:g}, got {value!r}")
    return value


def _build(cls: type, data: Any, prefix: str) -> Any:
    """Build dataclass ``cls`` from a mapping, naming any bad key by its dotted path."""
    if not isinstance(data, dict):
        raise ConfigError(f"{prefix.rstrip('.') or 'profile'} must be a table, got "
                          f"{reprlib.repr(data)}")
    names = {f.name for f in dataclasses.fields(cls)}
    for key in data:
        if key not in names:
            raise ConfigError(f"unknown config key {prefix + key!r}")
    kwargs = {}
    for f in dataclasses.fields(cls):
        key = prefix + f.name
        if f.name not in data and f.metadata.get("switch"):
            kwargs[f.name] = f.default
            continue
        if f.name not in data:
            raise ConfigError(f"missing config key {key!r}")
        hint = typing.get_type_hints(cls)[f.name]
        if dataclasses.is_dataclass(hint):
            kwargs[f.name] = _build(hint, data[f.name], key + ".")
        else:
            kwargs[f.name] = _check_value(cls, f, data[f.name], key)
    return cls(**kwargs)


def from_dict(data: dict) -> Config:
    """Build and validate a :class:`Config` from plain data (as in its JSON form)."""
    config = _build(Config, data, "")
    _check_consistency(config)
    return config


def _check_consistency(config: Config) -> None:
    """Checks that span several fields."""
    p = config.physics
    if p.middle_step >= p.steps:
        raise ConfigError(f"physics.middle_step must be < physics.steps ({p.steps}), got "
                          f"{p.middle_step}")
    cost = config.cost
    if round(cost.evaluation_s * 1e6) < 1 and round(cost.generation_s * 1e6) < 1:
        raise ConfigError(f"cost.evaluation_s or cost.generation_s must be at least 1e-6 (the "
                          f"clock's microsecond), got {cost.evaluation_s:g} and "
                          f"{cost.generation_s:g}: a generation must take virtual time, or a "
                          f"run never ends")
    models = config.models
    if models.features.endswith("_series") and models.feature_steps > p.middle_step:
        raise ConfigError(f"models.feature_steps must be at most physics.middle_step "
                          f"({p.middle_step}), got {models.feature_steps}: the series' steps "
                          f"lie in (0, T/2]")
    clients = config.clients
    if clients.opposing_users >= clients.users:
        raise ConfigError(f"clients.opposing_users must be below clients.users "
                          f"({clients.users}), got {clients.opposing_users}: an opposing "
                          f"condition keeps a rightmost user")
    if 2 * clients.users > config.evolution.population:
        raise ConfigError(f"clients.users must be at most half of evolution.population "
                          f"({config.evolution.population}), got {clients.users}: each user's "
                          f"first pair is two controllers no other user has")
    judge = config.clients.judge_steps
    if judge and not p.middle_step < judge <= p.steps:
        raise ConfigError(f"clients.judge_steps must be 0 or in ({p.middle_step}, {p.steps}], "
                          f"got {judge}: the client judges x at physics.middle_step of its "
                          f"steps")


def _merge(base: dict, override: dict) -> dict:
    """Recursively overlay ``override`` onto ``base``."""
    out = dict(base)
    for key, value in override.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _merge(out[key], value)
        else:
            out[key] = value
    return out


def _read_profile(source: str | Path, seen: tuple[str, ...] = ()) -> dict:
    """The raw table of a profile, with ``extends`` resolved."""
    path = Path(source) if str(source).endswith(".toml") else None
    if path is None:
        resource = PROFILE_DIR / f"{source}.toml"  # a name: never a path out of PROFILE_DIR
        if not str(source).isidentifier() or not resource.is_file():
            raise ConfigError(f"unknown profile {source!r} (known: {', '.join(registered())})")
        raw = resource.read_bytes()
    else:
        if not path.is_file():
            raise ConfigError(f"profile file {str(path)!r} "
                              f"{'is not a file' if path.exists() else 'does not exist'}")
        raw = path.read_bytes()
    try:
        data = tomllib.loads(raw.decode("utf-8-sig"))  # a BOM, as some editors save, dropped
    except UnicodeDecodeError:
        raise ConfigError(f"profile {str(source)!r} is not UTF-8 text") from None
    except tomllib.TOMLDecodeError as err:
        raise ConfigError(f"profile {str(source)!r} is not valid TOML: {err}") from None
    except RecursionError:
        raise ConfigError(f"profile {str(source)!r} nests arrays or tables too deeply") from None
    parent = data.pop("extends", None)
    if parent is None:
        return data
    if not isinstance(parent, str):
        raise ConfigError(f"profile {str(source)!r}: extends must be a profile name or a .toml "
                          f"file, got {parent!r}")
    if path is not None and parent.endswith(".toml"):
        parent = str(path.parent / parent)  # a file beside this one (an absolute path stays)
    if parent in seen:
        raise ConfigError(f"profile {str(source)!r} extends itself through {parent!r}")
    if len(seen) >= MAX_EXTENDS:
        raise ConfigError(f"profile {seen[0]!r} is more than {MAX_EXTENDS} profiles deep in "
                          f"extends (at {str(source)!r})")
    base = _read_profile(parent, (*seen, str(source)))
    if path is not None and not seen and "name" not in data:
        raise ConfigError(f"profile file {str(path)!r} extends {parent!r} under its name: give "
                          f"it a name of its own (name = \"...\"), the name its runs go under")
    return _merge(base, data)


def registered() -> list[str]:
    """The names of the profiles this package ships (``repro/profiles/<name>.toml``)."""
    return sorted(p.name[:-5] for p in PROFILE_DIR.iterdir() if p.name.endswith(".toml"))


def load_profile(source: str | Path = "paper") -> Config:
    """Load a profile by name (``"paper"``) or by the path of a ``.toml`` file."""
    return from_dict(_read_profile(source))



@dataclass(frozen=True)
class OwnName:
    """The check that runs saved under a profile's name are that profile's runs.

    A profile changed by overrides needs a name of its own (:meth:`check_changed`), and so does
    a profile file that calls itself a built-in profile with another configuration
    (:meth:`check_file`): else its runs would mix with, or pass for, that profile's. Its
    refusals speak the caller's words: how its user sets a key (``overrides``), how she renames
    a changed profile (``rename``), what a profile source is (``source``) and how a file names
    itself (``in_file``). The defaults are the Python API's (:func:`repro.configure`).
    """

    overrides: str = "set"
    rename: str = "set name=..."
    source: str = "profile"
    in_file: str = ""

    def check(self, source: str | Path | Config, base: Config, config: Config) -> None:
        """Both checks: ``config`` is ``base`` (loaded from ``source``) with the overrides."""
        self.check_changed(base, config)
        self.check_file(source, config)

    def check_changed(self, base: Config, config: Config) -> None:
        """Refuse ``config``, ``base`` changed, under ``base``'s name or another built-in one."""
        if config.sha256() == base.sha256():
            return
        if config.name == base.name:
            raise ConfigError(f"{self.overrides} changes profile {base.name}: runs of a changed "
                              f"profile need a name of their own ({self.rename}), or they would "
                              f"mix with its runs")
        if config.name in registered():
            raise ConfigError(f"{self.overrides} name={config.name} is the name of another "
                              f"profile: runs of a changed profile need a name of their own")

    def check_file(self, source: str | Path | Config, config: Config) -> None:
        """Refuse ``config`` from ``source``, not a built-in profile, under a built-in's name.

        Reading what such a file's runs left stays allowed (``docs/paper-libm.toml``, the
        config of the runs in ``results/libm``): only saving runs is refused.
        """
        if str(source) in registered() or config.name not in registered() \
                or config == load_profile(config.name):
            return
        raise ConfigError(f"{self.source} {source} calls itself {config.name!r}, a built-in "
                          f"profile's name, with another configuration: its runs would pass for "
                          f"that profile's; give it a name of its own{self.in_file}")
