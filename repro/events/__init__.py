"""The discrete-event run: SimPy server and clients over real physics and real training.

- :mod:`costs`: virtual time in integer microseconds and what each piece of work costs.
- :mod:`clients`: the surrogate users' client processes.
- :mod:`server`: the server process (AFPO, preferences, models, scores).
- :mod:`records`: the run's logs as typed Arrow tables, and the summary's schema.
- :mod:`run`: :func:`simulate`, one run as a pure function of (config, condition, index).

:func:`simulate` and ``STRATEGIES`` are imported from :mod:`run` on first use, so that reading
:mod:`records` (as the store does) loads neither SimPy nor the physics.
"""

__all__ = ["STRATEGIES", "simulate"]


def __getattr__(name: str):
    """``simulate`` and ``STRATEGIES`` from :mod:`repro.events.run`, imported when asked for."""
    if name in __all__:
        from repro.events import run

        return getattr(run, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
