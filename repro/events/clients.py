"""The surrogate users' clients: SimPy processes that answer a pair after the cadence.

A client judges the pair as the server evaluated it, or (``clients.judge_steps`` > 0, the
original's client) only its first ``judge_steps`` steps. The original's client re-ran the pair
itself, both robots in one ODE world, for 1000 steps (the server ran 1500), judged x at step
750 of that re-run and quit once either robot passed the line in it. In ODE each robot of such
a world moves bitwise as it does alone (``python -m benchmarks.ode_pair``), and the weights it
got as text (10 significant digits) are exact at 6 decimals, so its re-run is the server's
evaluation cut to 1000 steps: what this client judges. (A shared PyBullet world would instead
couple the two robots through its solver, an artefact the original did not have.)
"""

from __future__ import annotations

from collections.abc import Callable, Generator
from dataclasses import dataclass

import simpy

from repro.algo.surrogates import Surrogate
from repro.behavior import Behavior


@dataclass(frozen=True)
class Query:
    """A pair sent to a user: the controller being inserted and the one it is compared with."""

    user: int
    new_id: int
    against_id: int
    new: Behavior
    against: Behavior


ClientMaker = Callable[[simpy.Store, simpy.Store], Generator]
"""Makes a user's client process from her (inbox, outbox): a surrogate's, or a person's."""


@dataclass(frozen=True)
class Answer:
    """A user's preference as it reaches the server."""

    time_us: int
    query: Query
    new_won: bool


def client(env: simpy.Environment, *, surrogate: Surrogate, inbox: simpy.Store,
           outbox: simpy.Store, start_us: int, cadence_us: int, barrier_y: float,
           stop_on_barrier: bool, judge_steps: int = 0) -> Generator:
    """Answer each query ``cadence_us`` after receiving it; stop once shown a robot past Yb.

    The client starts at ``start_us`` (the second one later, as in the original code). The
    cadence runs from the moment the client takes the pair to the answer reaching the server.
    With ``judge_steps`` > 0 it sees, answers on and stops on only the first ``judge_steps``
    steps of each robot's evaluation (module docstring).
    """
    yield env.timeout(start_us)
    while True:
        query = yield inbox.get()
        new, against = query.new, query.against
        if judge_steps:
            new, against = new.first(judge_steps), against.first(judge_steps)
        if stop_on_barrier and (surrogate.stops(new, barrier_y)
                                or surrogate.stops(against, barrier_y)):
            return
        yield env.timeout(cadence_us)
        outbox.put(Answer(time_us=env.now, query=query,
                          new_won=surrogate.prefers_first(new, against)))
