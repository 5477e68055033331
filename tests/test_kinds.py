"""The registries of every kind (repro.kinds): the config's choices are their names, and each
refuses a name it does not hold where it is looked up."""

import ast
import dataclasses
import inspect

import pytest

from repro import config, experiment, kinds
from repro.algo import features, models, score, surrogates, teachers
from repro.axes import AXES, AxisError
from repro.errors import ReproError
from repro.events import timings
from repro.physics import simulation

REGISTRIES = {  # (config section, field): the registries that implement its choices
    (config.ClientConfig, "teacher"): [teachers.TEACHERS],
    (config.ClientConfig, "timing"): [timings.TIMINGS],
    (config.ModelConfig, "features"): [features.FEATURE_SETS],
    (config.ModelConfig, "arithmetic"): [models.LOOPS, models.PREDICTIONS],
    (config.PhysicsConfig, "engine"): [simulation.ENGINES],
    (config.ScoreConfig, "source"): [score.SOURCES],
}


def _choices(section, name):
    return next(f for f in dataclasses.fields(section) if f.name == name).metadata["choices"]


@pytest.mark.parametrize(("section", "name"), list(REGISTRIES), ids=str)
def test_the_configs_choices_are_the_registries_names(section, name):
    for registry in REGISTRIES[(section, name)]:
        assert tuple(registry) == _choices(section, name)


def test_every_conditions_users_are_criteria():
    assert {u for users in experiment.USERS.values() for u in users} == set(surrogates.CRITERIA)


@pytest.mark.parametrize("registry", [teachers.TEACHERS, timings.TIMINGS, features.FEATURE_SETS,
                                      models.LOOPS, simulation.ENGINES, surrogates.CRITERIA,
                                      score.SOURCES])
def test_each_registry_refuses_an_unknown_name_with_its_kind_and_names(registry):
    with pytest.raises(kinds.UnknownName, match=rf"unknown {registry.kind} 'nope' \(known: "):
        registry["nope"]
    assert issubclass(kinds.UnknownName, ReproError) and issubclass(kinds.UnknownName, ValueError)


def test_the_axes_refuse_an_unknown_axis_as_an_axis_error():
    with pytest.raises(AxisError, match=r"unknown axis 'nope' \(known: cadence, users"):
        AXES["nope"]


def test_a_registry_binds_exactly_its_kinds_names():
    with pytest.raises(TypeError, match="the teacher registry holds"):
        kinds.TEACHERS.registry({"exact": teachers.Exact})


@pytest.mark.parametrize("name", kinds.TEACHERS.names)
def test_a_configs_teacher_and_timing_are_their_registries_classes(quick_config, name):
    clients = dataclasses.replace(quick_config.clients, teacher=name)
    assert type(teachers.Teacher.of(clients)) is teachers.TEACHERS[name]
    for timing in kinds.TIMINGS.names:
        made = timings.Timing.of(dataclasses.replace(clients, timing=timing))
        assert type(made) is timings.TIMINGS[timing]


def test_the_kinds_names_sit_below_the_config_that_chooses_them():
    tree = ast.parse(inspect.getsource(kinds))
    imported = {node.module for node in ast.walk(tree) if isinstance(node, ast.ImportFrom)}
    assert {m for m in imported if m.startswith("repro")} == {"repro.errors"}
