"""One live run (``repro serve``): the run in a thread of its own, its people's pages beside it.

The run is :func:`repro.events.simulate` on a :class:`~repro.live.realtime.LiveEnvironment`,
with a :func:`~repro.live.answers.person` client for each user answered by a person. Her pair
goes to her seat at the :class:`~repro.live.desk.Desk`; her accepted choice comes back as a
call the environment places at a virtual instant of its own, where it is logged and her answer
enters the server's queue. When the run ends its directory is written as a simulated run's,
plus ``answers.parquet``; a stopped run writes nothing.

When the clock runs: it starts once the physics loop is compiled (so the first generation is
not late); when the first pair is shown to a person it stands still until a person answers
(:meth:`~repro.live.realtime.LiveEnvironment.hold`), then runs to the end. So a session with
people never ends before one of them answered, at any speed; the wall time waited is no virtual
time, so the replay is the same. A session without people never waits.
"""

from __future__ import annotations

import socket
import threading
import time
from collections.abc import Callable, Generator, Sequence
from pathlib import Path

import numpy as np
import pyarrow as pa
import simpy

from repro import store
from repro.behavior import N_WEIGHTS
from repro.config import Config
from repro.evaluations import Evaluations
from repro.events import simulate
from repro.events.clients import ClientMaker, Query
from repro.experiment import Run
from repro.live import web
from repro.live.answers import HUMAN, AnswerLog, check_users, person, users_label
from repro.live.desk import Desk
from repro.live.realtime import LiveEnvironment, Stopped

Tables = dict[str, pa.Table]


def machine_speed(config: Config, evaluations: Evaluations) -> float:
    """The speed at which this machine keeps up: virtual seconds of evaluation per wall second.

    Times a generation's worth of random controllers spread as ``evaluations`` spreads them
    (:meth:`~repro.evaluations.Evaluations.timed`) and divides the cost model's seconds per
    evaluation by the wall seconds each took: the speed at which a live run's generations go
    as fast as this machine computes them. Training may still take longer than its virtual
    cost; the clock then catches up after it.
    """
    wall_s, _ = evaluations.timed(config.physics, count=max(4, 2 * evaluations.jobs))
    return config.cost.evaluation_s / wall_s


def _arena(config: Config) -> dict:
    """The arena as the page draws it, in metres (the physics profile's dimensions)."""
    p = config.physics
    return {"barrier": {"y": p.barrier_y, "width": p.barrier_width,
                        "thickness": p.barrier_thickness},
            "light": {"x": p.light_position[0], "y": p.light_position[1], "size": p.light_size},
            "goal": {"x": p.goal_xy[0], "y": p.goal_xy[1]},
            "start": {"x": p.start_xy[0], "y": p.start_xy[1]},
            "body": {"width": p.body_size[0], "length": p.body_size[1]}}


def _path(xy: np.ndarray) -> list:
    """A body's path for the page: [x, y] per step, to the millimetre."""
    return np.round(xy, 3).tolist()


class Session:
    """One live run, its desk and its thread.

    Args:
        config: the configuration (its duration, cadence and costs).
        run: the run (its seed).
        users: who answers for each user (:func:`check_users`).
        speed: virtual seconds per wall second (:func:`machine_speed`: this machine's own).
        path: the run directory to write.
        force: replace a complete run there.
        evaluations: where the physics runs (in the run's thread by default).
    """

    def __init__(self, config: Config, *, run: Run, users: Sequence[str], speed: float,
                 path: Path, force: bool = False, evaluations: Evaluations | None = None,
                 ) -> None:
        self.config, self.run, self.path, self.force = config, run, path, force
        self.evaluations = Evaluations() if evaluations is None else evaluations
        self.users = check_users(run.condition, users, config.clients)
        self.env = LiveEnvironment(speed=speed)
        self.log = AnswerLog(self.env)
        people = [user for user, who in enumerate(self.users) if who == HUMAN]
        self.desk = Desk(people, about={"condition": run.condition, "users": list(self.users),
                                        "arena": _arena(config)})
        self.tables: Tables | None = None
        self.error: BaseException | None = None
        self._thread: threading.Thread | None = None
        self._shown = False  # a person was shown a pair

    def start(self) -> None:
        """Start the run in its thread."""
        self._thread = threading.Thread(target=self._main, daemon=True,
                                        name=f"repro-serve-{self.run.condition}")
        self._thread.start()

    def wait(self) -> None:
        """Wait for the run's end (Ctrl-C and SIGTERM still reach the waiting thread)."""
        if self._thread is not None:
            self._thread.join()

    def stop(self) -> None:
        """Stop the run if it still goes on (nothing is written), and wait for its thread."""
        if self._thread is not None and self._thread.is_alive():
            self.env.stop()
            self._thread.join()

    def outcome(self) -> Tables:
        """The run's tables once it ended and was written; its error if it failed."""
        if self.error is not None:
            raise self.error
        if self.tables is None:
            raise Stopped
        return self.tables

    def _main(self) -> None:
        try:
            self.tables = self._run()
            self.desk.end(f"it is saved in {self.path}")
        except Stopped:
            self.desk.end("it was stopped before its end, and nothing was saved")
        except BaseException as err:  # raised again in the caller's thread by outcome()
            self.error = err
            self.desk.end("it failed, and nothing was saved")

    def _run(self) -> Tables:
        humans = {user: self._client(user) for user in self.desk.users}
        jobs = self.evaluations.jobs  # one controller per process compiles its loop
        self.evaluations(np.zeros((jobs, N_WEIGHTS)), self.config.physics)
        self.env.sync()  # the clock starts now
        wall_start = time.monotonic()
        tables, provenance, timing = simulate(self.config, self.run, env=self.env,
                                              clients=humans, on_read=self.log.read,
                                              evaluations=self.evaluations)
        if humans:
            provenance["users"] = users_label(self.users)
            tables["answers"] = self.log.table()
        timing = {**timing, "wall_s": time.monotonic() - wall_start, "lag_s": self.env.lag_s}
        store.write_run(self.path, tables, provenance=provenance, timing=timing,
                        force=self.force)
        return tables

    def _client(self, user: int) -> ClientMaker:
        """The maker of ``user``'s client process: a person, answering at her seat."""
        def client(inbox: simpy.Store, outbox: simpy.Store) -> Generator:
            return person(self.env, inbox=inbox, outbox=outbox,
                          choose=lambda query: self._choose(user, query))

        return client

    def _choose(self, user: int, query: Query) -> simpy.Event:
        """Show ``query`` on ``user``'s seat; the event of her answer (run's thread)."""
        answered = self.env.event()

        def enter(pair: int, new_won: bool, wall_us: int,
                  entered: Callable[[], None]) -> None:  # the run's thread, alone at its instant
            self.log.enter(query, pair=pair, new_won=new_won, wall_us=wall_us)
            answered.succeed(new_won)
            entered()

        def deliver(pair: int, new_won: bool, wall_us: int,
                    entered: Callable[[], None]) -> None:  # the web's thread
            self.env.submit(lambda: enter(pair, new_won, wall_us, entered))

        if not self._shown:  # the first pair shown: the clock waits for the first answer
            self._shown = True
            self.env.hold()
        self.desk.show(user, robots=[(query.new_id, _path(query.new.xy)),
                                     (query.against_id, _path(query.against.xy))],
                       deliver=deliver)
        return answered


def serve(session: Session, *, sockets: list[socket.socket]) -> Tables:
    """Run ``session`` with its pages served on ``sockets`` until the run ends; its tables.

    Ctrl-C or SIGTERM in the calling thread stops the run (nothing is written), lets the pages
    say so, and is raised again.
    """
    site = web.Site(session.desk, sockets=sockets)
    site.start()
    try:
        session.start()
        session.wait()
    finally:
        session.stop()
        site.close()
    return session.outcome()
