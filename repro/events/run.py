"""One run of the experiment as a pure function of (config, condition, run index)."""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping

import numpy as np
import pyarrow as pa
import simpy

from repro import seeding, summary
from repro.algo.surrogates import Surrogate
from repro.algo.teachers import Teacher
from repro.config import Config
from repro.evaluations import Evaluations
from repro.events.clients import Answer, ClientMaker, client
from repro.events.costs import CostModel, network_scale, to_us
from repro.events.records import Recorder
from repro.events.server import Server
from repro.events.timings import Timing
from repro.experiment import Run, users
from repro.provenance import make as provenance_of


def simulate(config: Config, run: Run, *,
             env: simpy.Environment | None = None,
             clients: Mapping[int, ClientMaker] | None = None,
             on_read: Callable[[Answer], None] | None = None,
             on_generation: Callable[[int, int], None] | None = None,
             evaluations: Evaluations | None = None,
             observe: Callable[[Server], None] | None = None,
             ) -> tuple[dict[str, pa.Table], dict[str, str], dict[str, float]]:
    """Run the server and its clients for ``config.run.duration_s`` virtual seconds.

    Returns the four logs (generations, preferences, models, summary), the provenance to
    store with them, and the real CPU seconds spent in all (worker processes included), in
    physics and in training (which vary from run to run and are kept apart from the logs).

    A live run (:mod:`repro.live`) passes its clock, its people's clients and an observer;
    a simulated run none of them.

    Args:
        config: the configuration (of the run's profile; the run's cadence applies).
        run: which run (its condition, its index and so its seed).
        env: the environment to run in; a new ``simpy.Environment`` by default.
        clients: the makers of some users' client processes, by user; every other user is
            answered by her condition's surrogate.
        on_read: told of each answer as the server reads it, at the virtual time it reads it.
        on_generation: told (generation, virtual microseconds) as each generation is logged,
            e.g. to show progress.
        evaluations: where the physics runs (:class:`repro.evaluations.Evaluations`); in this
            process by default. It cannot change a byte of the logs.
        observe: told the server as each generation is logged, for a study to read its
            population (:mod:`repro.stats.learnability`); it must change nothing.
    """
    config = run.config(config)
    cpu_start = time.process_time()
    env = simpy.Environment() if env is None else env
    clients = clients or {}
    strategies = users(run.condition, config.clients)
    seed = run.seed_sequence()  # the run's streams and each user's
    inboxes = [simpy.Store(env) for _ in strategies]
    answers = simpy.Store(env)
    recorder = Recorder()
    evaluations = Evaluations() if evaluations is None else evaluations
    physics_before, elsewhere_before = evaluations.cpu_s, evaluations.elsewhere_s
    end_us = to_us(config.run.duration_s)
    costs = CostModel(config.cost, network_scale(config.models))
    server = Server(env, config=config, n_users=len(strategies), strategies=strategies,
                    inboxes=inboxes, answers=answers, costs=costs,
                    rngs=seeding.streams(seed), recorder=recorder, end_us=end_us,
                    evaluations=evaluations, on_read=on_read,
                    on_generation=_observed(on_generation, observe, lambda: server),
                    clock_rng=_clock_rng(config, seed))
    timing, teacher = Timing.of(config.clients), Teacher.of(config.clients)
    for user, strategy in enumerate(strategies):
        if user in clients:
            env.process(clients[user](inboxes[user], answers))
            continue
        env.process(client(env, surrogate=Surrogate(strategy), inbox=inboxes[user],
                           outbox=answers,
                           start_us=to_us(user * config.clients.second_client_delay_s),
                           timing=timing, barrier_y=config.physics.barrier_y,
                           stop_on_barrier=config.clients.stop_on_barrier,
                           judge_steps=config.clients.judge_steps, teacher=teacher,
                           rngs=seeding.user_streams(seed, user)))
    env.process(server.run())
    env.run(until=end_us)
    tables = recorder.tables()
    if not config.run.log_endings:
        del tables["endings"]
    tables["summary"] = _summary(config, run, tables, server)
    provenance = provenance_of(config, run)
    elsewhere_s = evaluations.elsewhere_s - elsewhere_before
    return tables, provenance, {"cpu_s": time.process_time() - cpu_start + elsewhere_s,
                                "physics_s": evaluations.cpu_s - physics_before,
                                "training_s": server.training_s, "jobs": evaluations.jobs}


def _clock_rng(config: Config, seed: np.random.SeedSequence
               ) -> Callable[[int], np.random.Generator] | None:
    """A network's generator by the virtual microsecond it is made at, or None (the stream)."""
    if config.models.init_seed == "stream":
        return None
    return lambda now_us: seeding.clock_stream(seed, now_us // 1_000_000)


def _observed(on_generation: Callable[[int, int], None] | None,
              observe: Callable[[Server], None] | None,
              server: Callable[[], Server]) -> Callable[[int, int], None] | None:
    """``on_generation``, then ``observe`` of the server, as each generation is logged."""
    if observe is None:
        return on_generation

    def told(generation: int, now_us: int) -> None:
        if on_generation is not None:
            on_generation(generation, now_us)
        observe(server())

    return told


def _summary(config: Config, run: Run, tables: dict[str, pa.Table], server: Server) -> pa.Table:
    """The run's summary (:func:`repro.summary.make`) with what only its server knows."""
    first = server.first_past_barrier
    return summary.make(config, run, tables,
                        side="none" if first is None else first.side(config.physics.barrier_y),
                        training_share=min(server.training_us, server.end_us) / server.end_us)
