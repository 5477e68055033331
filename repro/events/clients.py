"""The surrogate users' clients: SimPy processes that answer a pair after the cadence."""

from __future__ import annotations

from collections.abc import Generator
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


@dataclass(frozen=True)
class Answer:
    """A user's preference as it reaches the server."""

    time_us: int
    query: Query
    new_won: bool


def client(env: simpy.Environment, *, surrogate: Surrogate, inbox: simpy.Store,
           outbox: simpy.Store, start_us: int, cadence_us: int, barrier_y: float,
           stop_on_barrier: bool) -> Generator:
    """Answer each query ``cadence_us`` after receiving it; stop once shown a robot past Yb.

    The client starts at ``start_us`` (the second one later, as in the original code). The
    cadence runs from the moment the client takes the pair to the answer reaching the server.
    """
    yield env.timeout(start_us)
    while True:
        query = yield inbox.get()
        if stop_on_barrier and (surrogate.stops(query.new, barrier_y)
                                or surrogate.stops(query.against, barrier_y)):
            return
        yield env.timeout(cadence_us)
        outbox.put(Answer(time_us=env.now, query=query,
                          new_won=surrogate.prefers_first(query.new, query.against)))
