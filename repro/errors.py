"""The root of the errors this package raises on purpose, on the ground floor.

:class:`ReproException` is the one root of everything the package raises on purpose; a builtin
error raised by the package means a programming error. Under it:

- :class:`ReproError`: every error that means "this input, place or job cannot be used" (a
  config, a run's key, the store, a batch, the command line, a replay), so the command line
  turns any of them into its one line and exit status 2 by catching one class. Each keeps the
  builtin base it had (``ValueError`` for a bad value, ``RuntimeError`` for a store or a job),
  so code that catches those still does.
- the others, which are not the user's input: a worker that died (:class:`repro.pool.WorkerDied`)
  and an answer a live page sent that the desk refuses (:class:`repro.live.desk.Refused`, told
  to the page).

Control flow stays apart, each said where it is defined: :class:`Drained` (a drain asked),
:class:`repro.live.realtime.Stopped` (a live run stopped) and the command line's
``Terminated`` (SIGTERM).
"""


class ReproException(Exception):
    """The root of everything this package raises on purpose."""


class ReproError(ReproException):
    """Bad input, a store that cannot be used, a job that cannot run: one line to the user."""


class InputError(ReproError, ValueError):
    """A value given (a condition's users, a root to read, runs to fit) that cannot be used."""


class StoreError(ReproError, RuntimeError):
    """A run directory or file is missing, corrupt, foreign or in the way; names the path.

    Here, not in :mod:`repro.store`, because :class:`repro.experiment.Run` (below the store)
    raises it for a place that names no run.
    """


class Drained(Exception):
    """A batch asked (SIGUSR1) to start no more runs stopped once those in flight were done.

    Not a :class:`ReproException`: control flow (nothing was wrong), and the command line says
    so in its own line.
    """
