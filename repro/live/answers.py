"""A person's answers: her client process, their record (``answers.parquet``), feeding them back.

:func:`check_users` says who answers for each user of a condition: a person (``human``) or
that user's own surrogate. :func:`person` is the client of a user answered by a person, live or
replayed: it takes each pair as soon as the server sends it and passes her answer on at the
virtual instant it arrives. What it is told to wait for is the only difference: a live run
waits for the page (:mod:`repro.live.session`), a replay for the recorded answer
(:class:`Recorded`, :func:`replay`: SimPy's ordinary environment, no web server, no real-time
clock).

:class:`AnswerLog` records, for each of her answers, the pair, the winner, the virtual time it
entered the server's queue (``time_us``, the ``time_s`` of its row in ``preferences.parquet``),
the virtual time the server read it (``read_us``; null if the run ended first) and the wall
clock time the page's answer was accepted (``wall_time``, which no replay reproduces).
"""

from __future__ import annotations

from collections.abc import Callable, Generator, Sequence

import pyarrow as pa
import simpy

from repro import experiment
from repro.config import ClientConfig, Config
from repro.errors import InputError, ReproError
from repro.evaluations import Evaluations
from repro.events import simulate
from repro.events.clients import Answer, Query
from repro.experiment import Run

ANSWERS_SCHEMA = pa.schema([
    ("user", pa.int64()), ("pair", pa.int64()), ("new_id", pa.int64()),
    ("against_id", pa.int64()), ("winner_id", pa.int64()), ("time_us", pa.int64()),
    ("read_us", pa.int64()), ("wall_time", pa.timestamp("us", tz="UTC")),
])


class ReplayError(ReproError, ValueError):
    """The recorded answers do not fit the run being replayed (it asked other pairs)."""


HUMAN = "human"  # a user answered by a person, in the provenance's ``users``


def users_label(users: Sequence[str]) -> str:
    """The provenance's ``users`` of a live run, e.g. ``human,leftmost``."""
    return ",".join(users)


def check_users(condition: str, users: Sequence[str] | None,
                clients: ClientConfig) -> tuple[str, ...]:
    """Return who answers for each user of ``condition``: ``human`` or that user's surrogate.

    ``None``: a person for every user.

    Raises:
        InputError: the count is not the condition's, or a surrogate is not the condition's
            for its user (a surrogate keeps its condition's side; only people are added).
    """
    strategies = experiment.users(condition, clients)
    users = [HUMAN] * len(strategies) if users is None else users
    if len(users) != len(strategies):
        raise InputError(f"the {condition} condition has {len(strategies)} user(s), "
                         f"{len(users)} given ({' '.join(users)})")
    for user, (who, strategy) in enumerate(zip(users, strategies, strict=True)):
        if who not in (HUMAN, strategy):
            raise InputError(f"user {user} of the {condition} condition is {HUMAN} or "
                             f"{strategy}, not {who}")
    return tuple(users)


def person(env: simpy.Environment, *, inbox: simpy.Store, outbox: simpy.Store,
           choose: Callable[[Query], simpy.Event]) -> Generator:
    """A person's client: take each pair when it is sent; answer it when her choice comes.

    Args:
        env: the run's environment.
        inbox: the pairs the server sends her.
        outbox: the server's queue of answers.
        choose: gives the event of her answer to a pair; its value is whether the new
            controller won, and the answer enters the queue at the instant it fires.
    """
    while True:
        query = yield inbox.get()
        new_won = yield choose(query)
        outbox.put(Answer(time_us=env.now, query=query, new_won=new_won))


class AnswerLog:
    """The people's answers of one run, as they enter the server's queue and as it reads them.

    Args:
        env: the run's environment (its clock stamps each entry and reading).
    """

    def __init__(self, env: simpy.Environment) -> None:
        self.env = env
        self.rows: list[dict] = []
        self._unread: dict[tuple[int, int], dict] = {}

    def enter(self, query: Query, *, pair: int, new_won: bool, wall_us: int) -> None:
        """Record her answer to ``query``, the ``pair``-th she was shown, entering the queue now."""
        row = dict(user=query.user, pair=pair, new_id=query.new_id, against_id=query.against_id,
                   winner_id=query.new_id if new_won else query.against_id,
                   time_us=self.env.now, read_us=None, wall_time=wall_us)
        self.rows.append(row)
        self._unread[(query.user, self.env.now)] = row

    def read(self, answer: Answer) -> None:
        """Note that the server reads ``answer`` now (the server's ``on_read``: all users)."""
        row = self._unread.pop((answer.query.user, answer.time_us), None)
        if row is not None:
            row["read_us"] = self.env.now

    def table(self) -> pa.Table:
        """The answers in the order they entered the queue."""
        return pa.Table.from_pylist(self.rows, schema=ANSWERS_SCHEMA)


class Recorded:
    """A person's recorded answers, fed back at their recorded virtual times (a replay).

    Args:
        env: the replay's environment.
        answers: the run's ``answers.parquet`` (:data:`ANSWERS_SCHEMA`).
        log: the replay's own log, which records each answer again as it enters.

    Raises:
        ReplayError: the table does not have the answers' columns, or an answer lacks one of
            its values (only ``read_us`` may be null).
    """

    def __init__(self, env: simpy.Environment, *, answers: pa.Table, log: AnswerLog) -> None:
        if not answers.schema.remove_metadata().equals(ANSWERS_SCHEMA):
            raise ReplayError(f"answers.parquet has columns {answers.schema.names}, expected "
                              f"{ANSWERS_SCHEMA.names}")
        if missing := [name for name in ANSWERS_SCHEMA.names
                       if name != "read_us" and answers.column(name).null_count]:
            raise ReplayError(f"answers.parquet has {answers.column(missing[0]).null_count} "
                              f"empty (null) {missing[0]} values; every answer has one")
        self.env = env
        self.log = log
        self._rows: dict[int, list[dict]] = {}
        for row in answers.to_pylist():
            self._rows.setdefault(row["user"], []).append(row)

    def choose(self, query: Query) -> simpy.Event:
        """The event of the recorded answer to ``query``; one that never fires after her last.

        Raises:
            ReplayError: the recording answers another pair here, names a winner not of the
                pair, or answers it before it was sent.
        """
        rows = self._rows.get(query.user, [])
        if not rows:
            return self.env.event()
        row = rows.pop(0)
        if (row["new_id"], row["against_id"]) != (query.new_id, query.against_id):
            raise ReplayError(f"user {query.user} was asked pair {row['pair']} as "
                              f"({query.new_id}, {query.against_id}); the recording answers "
                              f"({row['new_id']}, {row['against_id']})")
        if row["winner_id"] not in (query.new_id, query.against_id):
            raise ReplayError(f"user {query.user}'s answer to pair {row['pair']} names "
                              f"{row['winner_id']} the winner, not one of the pair "
                              f"({query.new_id}, {query.against_id})")
        if row["time_us"] < self.env.now:
            raise ReplayError(f"user {query.user}'s answer to pair {row['pair']} is recorded "
                              f"at {row['time_us']} us, before the pair was sent "
                              f"({self.env.now} us)")
        new_won = row["winner_id"] == query.new_id
        wall_us = pa.scalar(row["wall_time"], ANSWERS_SCHEMA.field("wall_time").type).value
        event = self.env.timeout(row["time_us"] - self.env.now, value=new_won)
        event.callbacks.append(lambda _event: self.log.enter(query, pair=row["pair"],
                                                             new_won=new_won, wall_us=wall_us))
        return event


def replay(config: Config, *, run: Run, users: Sequence[str], answers: pa.Table,
           evaluations: Evaluations | None = None,
           ) -> tuple[dict[str, pa.Table], dict[str, str]]:
    """Recompute a live run in SimPy's ordinary environment from its recorded answers.

    Its physics runs where ``evaluations`` says (in this process by default): the same bytes.

    Returns:
        Its five tables (``answers`` with the recorded wall clock times, which no replay
        makes) and its provenance.

    Raises:
        InputError: ``users`` do not fit the condition.
        ReplayError: the answers do not fit the pairs the run asks.
    """
    users = check_users(run.condition, users, config.clients)
    env = simpy.Environment()
    log = AnswerLog(env)
    recorded = Recorded(env, answers=answers, log=log)
    humans = {user: lambda inbox, outbox: person(env, inbox=inbox, outbox=outbox,
                                                 choose=recorded.choose)
              for user, who in enumerate(users) if who == HUMAN}
    tables, provenance, _ = simulate(config, run, env=env, clients=humans, on_read=log.read,
                                     evaluations=evaluations)
    if humans:
        provenance["users"] = users_label(users)
    tables["answers"] = log.table()
    return tables, provenance
