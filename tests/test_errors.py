"""The one error root (repro.errors): every exception class the package defines is under
ReproException, except the control flow said where it is defined."""

import importlib
import inspect
import pkgutil

import pytest

import repro
from repro.errors import Drained, InputError, ReproError, ReproException
from repro.live.desk import Malformed, Refused, Stale
from repro.live.realtime import Stopped
from repro.pool import WorkerDied

CONTROL_FLOW = {"Drained", "Stopped", "Terminated"}  # not errors: a drain, a stop, SIGTERM


def _defined_exceptions():
    for info in pkgutil.walk_packages(repro.__path__, "repro."):
        if info.name.endswith("__main__"):  # importing it runs the command line
            continue
        module = importlib.import_module(info.name)
        for _, value in inspect.getmembers(module, inspect.isclass):
            if issubclass(value, BaseException) and value.__module__ == info.name:
                yield value


def test_every_exception_the_package_defines_is_under_one_root_but_control_flow():
    defined = set(_defined_exceptions())
    assert {WorkerDied, Refused, Stale, Malformed, InputError, Drained, Stopped} <= defined
    outside = {e.__name__ for e in defined if not issubclass(e, ReproException)}
    assert outside == CONTROL_FLOW


@pytest.mark.parametrize(("error", "builtin"), [(WorkerDied, RuntimeError),
                                                (InputError, ValueError)])
def test_the_root_keeps_each_errors_builtin_base_and_only_input_is_the_users(error, builtin):
    assert issubclass(error, builtin) and issubclass(error, ReproException)
    assert issubclass(error, ReproError) == (error is InputError)
