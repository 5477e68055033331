"""The root of the errors this package raises on purpose, on the ground floor.

Every error that means "this input, place or job cannot be used" derives from
:class:`ReproError` (a config, a run's key, the store, a batch, the command line, a replay), so
the command line turns any of them into its one line and exit status 2 by catching one class.
Each keeps the builtin base it had (``ValueError`` for a bad value, ``RuntimeError`` for a
store or a job), so code that catches those still does.
"""


class ReproError(Exception):
    """Bad input, a store that cannot be used, a job that cannot run: one line to the user."""


class StoreError(ReproError, RuntimeError):
    """A run directory or file is missing, corrupt, foreign or in the way; names the path.

    Here, not in :mod:`repro.store`, because :mod:`repro.layout` (below the store) raises it
    for a place that names no run.
    """


class Drained(Exception):
    """A batch asked (SIGUSR1) to start no more runs stopped once those in flight were done.

    Not a :class:`ReproError`: nothing was wrong, and the command line says so in its own line.
    """
