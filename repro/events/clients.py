"""The surrogate users' clients: SimPy processes that answer a pair after the cadence.

A client judges the pair as the server evaluated it, or (``clients.judge_steps`` > 0, the
original's client) only its first ``judge_steps`` steps. The original's client re-ran the pair
itself, both robots in one ODE world, for 1000 steps (the server ran 1500), judged x at step
750 of that re-run and quit once either robot passed the line in it. In ODE each robot of such
a world moves bitwise as it does alone (``python -m benchmarks.ode_pair``), and the weights it
got as text (10 significant digits) are exact at 6 decimals, so its re-run is the server's
evaluation cut to 1000 steps: what this client judges. (A shared PyBullet world would instead
couple the two robots through its solver, an artefact the original did not have.)

How a client answers is its user's: her teacher (:mod:`repro.algo.teachers`: exact, as the
paper's users, or stochastic, mistaken, skipping, finding pairs equal) and her timing
(:mod:`repro.events.timings`: every answer a fixed cadence after its pair, as the paper's, or
drawn; and when she leaves), each drawing from her own streams (:func:`repro.seeding.user_streams`).
"""

from __future__ import annotations

from collections.abc import Callable, Generator
from dataclasses import dataclass

import numpy as np
import simpy

from repro.algo.surrogates import Surrogate
from repro.algo.teachers import Exact, Teacher
from repro.behavior import Behavior
from repro.events.timings import Timing

EXACT = Exact()  # the paper's users' teacher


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
    new_won: bool | None  # None: she skipped the pair (a ``skip`` teacher)


def client(env: simpy.Environment, *, surrogate: Surrogate, inbox: simpy.Store,
           outbox: simpy.Store, start_us: int, timing: Timing, barrier_y: float,
           stop_on_barrier: bool, judge_steps: int = 0, teacher: Teacher = EXACT,
           rngs: dict[str, np.random.Generator] | None = None) -> Generator:
    """Answer each query after her timing's wait; stop once shown a robot past Yb, or gone.

    The client starts at ``start_us`` (the second one later, as in the original code). The
    wait runs from the moment the client takes the pair to the answer reaching the server.
    Her ``teacher`` answers from the surrogate's margin; a skipped pair reaches the server as
    an answer of None, after the same wait. With ``judge_steps`` > 0 she sees, answers on and
    stops on only the first ``judge_steps`` steps of each robot's evaluation (module
    docstring). ``rngs`` are her own streams (:func:`repro.seeding.user_streams`), needed
    unless teacher and timing are exact and fixed.
    """
    rngs = rngs or {}
    yield env.timeout(start_us)
    while True:
        query = yield inbox.get()
        new, against = query.new, query.against
        if judge_steps:
            new, against = new.first(judge_steps), against.first(judge_steps)
        if stop_on_barrier and (surrogate.stops(new, barrier_y)
                                or surrogate.stops(against, barrier_y)):
            return
        wait = timing.wait_us(rngs.get("timing"))
        if timing.leave_us and env.now + wait > timing.leave_us:
            return
        yield env.timeout(wait)
        margin = surrogate.margin(new, against)
        outbox.put(Answer(time_us=env.now, query=query,
                          new_won=teacher.answer(margin, rngs.get("teacher"))))
