"""The discrete-event run: SimPy server and clients over real physics and real training.

- :mod:`costs`: virtual time in integer microseconds and what each piece of work costs.
- :mod:`clients`: the surrogate users' client processes.
- :mod:`timings`: when a user answers, one class a kind of timing.
- :mod:`server`: the server process (AFPO, preferences, models, scores).
- :mod:`records`: the run's logs as typed Arrow tables.
- :mod:`run`: :func:`simulate`, one run as a pure function of (config, condition, index).
"""

from repro.events.run import simulate

__all__ = ["simulate"]
