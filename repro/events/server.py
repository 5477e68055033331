"""The server: AFPO, preference gathering and user modelling as one SimPy process (paper 3.3)."""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Collection, Generator

import numpy as np
import simpy

from repro import physics
from repro.algo import afpo, diagnostics, features, fitness, models, preferences, score
from repro.algo.surrogates import CRITERIA
from repro.behavior import Behavior
from repro.config import Config
from repro.evaluations import Evaluations
from repro.events.clients import Answer, Query
from repro.events.costs import CostModel
from repro.events.records import Recorder


class Server:
    """The server's state and its process :meth:`run`.

    Each generation, in the paper's order: breed, evaluate the controllers not yet evaluated
    (their cost in virtual time), score them (sigma), read the answers that have arrived (in
    order of arrival, ties by user), store them and send each user her next pair, retrain the
    models of a user whose insertion completed (training blocks the server) and rescore, log a
    row. Answers that reach the server at the same instant as its check are read in that check.

    Invariant: ``sigma`` is always the score of the current population under the current
    models, so every ranking (breeding, newcomers, the first pairs, the log) uses the sigma of
    the population it ranks; the first breeding already uses the first model, as the original
    rescored before breeding. ``score.source`` (a study switch) says where each model's scores
    come from (:func:`repro.algo.score.source_scores`); the models are trained and charged the
    same in every source.
    """

    def __init__(self, env: simpy.Environment, *, config: Config, n_users: int,
                 strategies: tuple[str, ...], inboxes: list[simpy.Store], answers: simpy.Store,
                 costs: CostModel, rngs: dict[str, np.random.Generator], recorder: Recorder,
                 end_us: int, evaluations: Evaluations,
                 on_read: Callable[[Answer], None] | None = None,
                 on_generation: Callable[[int, int], None] | None = None,
                 clock_rng: Callable[[int], np.random.Generator] | None = None) -> None:
        if len(strategies) != n_users:
            raise ValueError(f"{n_users} users need {n_users} strategies, got {strategies}")
        self.env = env
        self.criteria = tuple(CRITERIA[s] for s in strategies)
        self.config = config
        self.inboxes = inboxes
        self.answers = answers
        self.costs = costs
        self.rngs = rngs
        self.log = recorder
        self.end_us = end_us
        self.evaluations = evaluations  # where the physics runs: here or in worker processes
        self.on_read = on_read  # told of each answer as it is read (a live run records when)
        self.on_generation = on_generation  # told (generation, virtual us) of each logged one
        self.clock_rng = clock_rng  # models.init_seed "clock_second": a network's generator by us
        self.goal_light = physics.goal_light(config.physics)
        size = config.evolution.population
        self.population = afpo.random_population(
            size=size, init_range=config.evolution.init_range, rng=rngs["evolution"], first_id=0,
            decimals=config.evolution.weight_decimals)
        self.next_id = size
        self.evaluated: dict[int, tuple[Behavior, float]] = {}
        self.shown: dict[int, Behavior] = {}
        self.shown_fu: dict[int, float] = {}
        width = features.width(config.models)
        self.tables = [preferences.UserTable(width) for _ in range(n_users)]
        self.waiting = [False] * n_users
        in_order = config.clients.newcomer == "previous_sort"  # who is shown: chosen once
        self._first_pairs = self._first_pairs_in_order if in_order else self._first_pairs_fittest
        self._newcomer = self._newcomer_in_order if in_order else self._newcomer_fittest
        self.trained: dict[str, models.TrainResult] = {}
        self.predictions: dict[str, np.ndarray] = {}  # each model's Q over ``sigma_ids``
        self.sigma = np.full(size, config.score.initial)
        self.sigma_ids = self.population.ids.copy()  # the population ``sigma`` belongs to
        self.rule = "none"
        self.generation = 0
        self.new_count = 0
        self.first_past_barrier: Behavior | None = None
        self.training_s = 0.0  # real CPU seconds of training
        self.training_us = 0  # virtual microseconds the server was blocked training

    # -- the process ------------------------------------------------------------------------

    def run(self) -> Generator:
        """The server's life: first generation, first pairs, one wait, then evolve forever."""
        if not (yield from self._evaluate()):
            return
        yield from self._rescore()
        self._log_generation()
        self._send_first_pairs()
        first = yield self.answers.get()
        yield from self._take_answers([first])
        while True:
            before, fitness = self.population, self._fitness()
            self.population, self.next_id = afpo.next_generation(
                before, fitness=fitness, rng=self.rngs["evolution"],
                config=self.config.evolution, next_id=self.next_id)
            if self.config.run.log_endings:
                self._log_endings(before, fitness)
            self.generation += 1
            if not (yield from self._evaluate()):
                return
            yield from self._rescore()
            yield self.env.timeout(0)  # answers arriving at this very instant count now
            arrived, self.answers.items = list(self.answers.items), []
            yield from self._take_answers(arrived)
            self._offer_newcomers()
            self._log_generation()

    # -- evolution --------------------------------------------------------------------------

    def _evaluate(self) -> Generator:
        """Simulate the population's new controllers; False if that would pass the end."""
        ids = self.population.ids
        new = [k for k, cid in enumerate(ids) if int(cid) not in self.evaluated]
        cost = self.costs.evaluations(len(new)) + self.costs.generation()
        if self.env.now + cost > self.end_us:
            return False
        self.evaluated = {int(c): self.evaluated[int(c)] for c in ids if int(c) in self.evaluated}
        behaviors = self.evaluations(self.population.weights[new], self.config.physics)
        for k, behavior in zip(new, behaviors, strict=True):
            fu = fitness.unscaled_fitness(behavior.light, self.goal_light,
                                          config=self.config.fitness)
            self.evaluated[int(ids[k])] = (behavior, fu)
            if self.first_past_barrier is None and behavior.reached(self._barrier_y):
                self.first_past_barrier = behavior
        self.new_count = len(new)
        yield self.env.timeout(cost)
        return True

    @property
    def _barrier_y(self) -> float:
        return self.config.physics.barrier_y

    def _behaviors(self) -> list[Behavior]:
        return [self.evaluated[int(c)][0] for c in self.population.ids]

    def _fitness(self) -> np.ndarray:
        if not np.array_equal(self.sigma_ids, self.population.ids):
            raise RuntimeError("sigma belongs to another population (rescore after breeding)")
        fu = np.array([self.evaluated[int(c)][1] for c in self.population.ids])
        return fitness.scaled_fitness(fu, self.sigma)

    def ranked_ids(self, mask: np.ndarray | None = None) -> list[int]:
        """Population ids by fitness, best first (ties: the newer id first)."""
        f = self._fitness()
        ids = self.population.ids
        order = np.lexsort((-ids, -f))
        return [int(ids[k]) for k in order if mask is None or mask[k]]

    # -- preferences ------------------------------------------------------------------------

    def _send(self, user: int, new_id: int, against_id: int) -> None:
        self.inboxes[user].put(Query(user=user, new_id=new_id, against_id=against_id,
                                     new=self.shown[new_id], against=self.shown[against_id]))

    def _start(self, user: int, new_id: int) -> None:
        """Show ``new_id`` to ``user``: add it to her archive and ask the first question."""
        self.shown[new_id], self.shown_fu[new_id] = self.evaluated[new_id]
        seen = features.of(self.shown[new_id], self.config.models)
        against = self.tables[user].start_insertion(new_id, seen)
        if against is not None:
            self._send(user, new_id, against)

    def _send_first_pairs(self) -> None:
        """Each user's first pair: the paper's (the front's best four) or the original's."""
        pairs = self._first_pairs()
        for user, (a, b) in enumerate(pairs):
            self._start(user, a)
            self._start(user, b)
        for user in range(len(pairs), len(self.tables)):
            self.waiting[user] = True

    def _first_pairs_fittest(self) -> list[tuple[int, int]]:
        """The paper's first pairs: the Pareto front's best, by the current ranking."""
        front = afpo.pareto_front(fitness=self._fitness(), ages=self.population.ages,
                                  ids=self.population.ids)
        return preferences.first_pairs(ranked_front_ids=self.ranked_ids(front),
                                       ranked_population_ids=self.ranked_ids(),
                                       n_users=len(self.tables))

    def _first_pairs_in_order(self) -> list[tuple[int, int]]:
        """The original's first pairs (``tau.cpp``).

        User 0 gets the random population's first two, each next user the next two of
        :func:`preferences.pick_in_order`.
        """
        ids = [int(c) for c in self.population.ids]
        pairs, taken = [(ids[0], ids[1])], {ids[0], ids[1]}
        for _ in range(1, len(self.tables)):
            pair = []
            for _ in range(2):
                pick = self._pick_in_order(taken)
                if pick is None:
                    raise RuntimeError("no controller left for a first pair")
                pair.append(pick)
                taken.add(pick)
            pairs.append(tuple(pair))
        return pairs

    def _newcomer_fittest(self) -> int | None:
        """The paper's newcomer: the fittest nobody has seen, by the current ranking."""
        return preferences.pick_newcomer(ranked_population_ids=self.ranked_ids(),
                                         seen=self.shown.keys())

    def _newcomer_in_order(self) -> int | None:
        """The original's newcomer: :meth:`_pick_in_order` over those nobody has seen."""
        return self._pick_in_order(self.shown)

    def _pick_in_order(self, excluded: Collection[int]) -> int | None:
        """The original's pick over the population in its order (``Genome_Get_Best_But_Not``)."""
        fu = {**self.shown_fu, **{c: f for c, (_, f) in self.evaluated.items()}}
        return preferences.pick_in_order(population_ids=self.population.ids, fu=fu,
                                         excluded=excluded)

    def _offer_newcomers(self) -> None:
        """Give each user whose insertion is done the next controller nobody has seen.

        The paper's rule (``clients.newcomer = "fittest"``) or the original's
        (``"previous_sort"``), chosen when the server is made.
        """
        for user, waiting in enumerate(self.waiting):
            if not waiting:
                continue
            newcomer = self._newcomer()
            if newcomer is not None:
                self.waiting[user] = False
                self._start(user, newcomer)

    def _take_answers(self, arrived: list[Answer]) -> Generator:
        """Store each answer, ask the next question, retrain where an insertion completed."""
        for answer in sorted(arrived, key=lambda a: (a.time_us, a.query.user)):
            if self.on_read is not None:
                self.on_read(answer)
            q = answer.query
            table = self.tables[q.user]
            if answer.new_won is None:  # she skipped the pair: its new controller leaves her table
                table.abandon()
                self.waiting[q.user] = True
                self._offer_newcomers()
                continue
            known = table.known_entries()
            next_against = table.record(new_won=answer.new_won)
            self.log.add(
                "preferences", time_s=answer.time_us / 1e6, user=q.user, new_id=q.new_id,
                against_id=q.against_id, winner_id=q.new_id if answer.new_won else q.against_id,
                inferred=table.known_entries() - known - 2,
                new_x_middle=q.new.x_middle, new_max_y=q.new.max_y,
                against_x_middle=q.against.x_middle, against_max_y=q.against.max_y)
            if next_against is not None:
                self._send(q.user, q.new_id, next_against)
                continue
            self.waiting[q.user] = True
            self._offer_newcomers()
            yield from self._train(q.user)

    # -- user models ------------------------------------------------------------------------

    def _train(self, user: int) -> Generator:
        """Retrain ``user``'s model and, with two users or more, the collective one; rescore.

        The server is blocked meanwhile (the training's cost in virtual time).
        """
        jobs = {f"u{user}": [self.tables[user].complete()]}
        if len(self.tables) >= 2 and self._collective_due(user):
            jobs["coll"] = self._collective_tables(user)
        cost = 0
        for name, tables in jobs.items():
            tables = [t for t in tables if len(t[0]) >= 2]
            if not tables:
                continue
            start = time.process_time()
            rng = (self.rngs["models"] if self.clock_rng is None
                   else self.clock_rng(self.env.now + cost))
            result = models.train_model(tables=tables, config=self.config.models, rng=rng,
                                        max_updates=self._updates_left(cost))
            self.training_s += time.process_time() - start
            self.trained[name] = result
            cost += self.costs.training(result.updates) + self.costs.scoring(result.checks)
            self.log.add("models", time_s=self.env.now / 1e6, model=name,
                         controllers=result.n_controllers, entries=result.n_entries,
                         sweeps=result.sweeps, updates=result.updates, checks=result.checks,
                         success=result.success, error=result.error)
        self.training_us += cost
        yield self.env.timeout(cost)
        yield from self._rescore()

    def _collective_tables(self, user: int) -> list[tuple[np.ndarray, np.ndarray]]:
        """The collective model's tables: in user order, or the answering user's first."""
        order = list(range(len(self.tables)))
        if self.config.models.collective == "all_ready":
            order.remove(user)
            order.insert(0, user)
        return [self.tables[k].complete() for k in order]

    def _collective_due(self, user: int) -> bool:
        """Whether the collective model is trained now (``models.collective``).

        ``"always"``: after every answered insertion; ``"all_ready"``: once every other user
        has a model (user ``user``'s is trained just before it).
        """
        if self.config.models.collective == "always":
            return True
        return all(f"u{k}" in self.trained for k in range(len(self.tables)) if k != user)

    def _updates_left(self, spent_us: int) -> int | None:
        """How many updates fit before the run ends: training past the end changes nothing."""
        per_update = self.config.cost.update_s
        if per_update == 0:
            return None
        return int((self.end_us - self.env.now - spent_us) / 1e6 / per_update) + 1

    def _rescore(self) -> Generator:
        """Recompute sigma over the population from the models there are (paper 3.3.4)."""
        behaviors = self._behaviors()
        seen = np.array([features.of(b, self.config.models) for b in behaviors])
        size = len(seen)
        self.predictions = {n: score.pair_predictions(self.trained[n].params, seen)
                            for n in self.trained}
        scores = score.source_scores(self.config.score, predictions=self.predictions,
                                     behaviors=behaviors, criteria=self.criteria)
        errors = {n: self.trained[n].error for n in self.trained}
        self.sigma, self.rule = score.coordinate(scores=scores, errors=errors,
                                                 initial=self.config.score.initial, size=size)
        self.sigma_ids = self.population.ids.copy()
        yield self.env.timeout(self.costs.scoring(len(self.trained) * size * size))

    # -- logging ----------------------------------------------------------------------------

    def _log_generation(self) -> None:
        f = self._fitness()
        pop = self.population
        front = afpo.pareto_front(fitness=f, ages=pop.ages, ids=pop.ids)
        best = self.ranked_ids()[0]
        k = int(np.flatnonzero(pop.ids == best)[0])
        behaviors = self._behaviors()
        behavior, fu = self.evaluated[best]
        x_middle = np.array([b.x_middle for b in behaviors])
        judges = {"u0": self.criteria[0], "u1": self.criteria[min(1, len(self.criteria) - 1)],
                  "coll": self.criteria[0]}  # the collective model: by user 0's criterion
        agree = {f"agree_{name}": _or_null(diagnostics.pair_agreement(
            self.predictions[name], judge.margins(behaviors)))
            if name in self.predictions else None for name, judge in judges.items()}
        self.log.add(
            "generations", generation=self.generation, time_s=self.env.now / 1e6, best_id=best,
            best_fu=fu, best_sigma=float(self.sigma[k]), best_fitness=float(f[k]),
            best_age=int(pop.ages[k]), best_max_y=behavior.max_y, rule=self.rule,
            above_barrier=sum(b.reached(self._barrier_y) for b in behaviors),
            ended_above=sum(b.ended(self._barrier_y) for b in behaviors),
            front_size=int(front.sum()), evaluations=self.new_count,
            spearman_sigma_x=_or_null(diagnostics.spearman(self.sigma, x_middle)), **agree,
            best_weights=pop.weights[k].tolist())
        if self.on_generation is not None:
            self.on_generation(self.generation, self.env.now)

    def _log_endings(self, before: afpo.Population, fitness: np.ndarray) -> None:
        """Log each controller that ended past the line and left in this step, and why."""
        ended = np.array([self.evaluated[int(c)][0].ended(self._barrier_y) for c in before.ids])
        kept = np.isin(before.ids, self.population.ids)
        dominated = afpo.dominance(fitness=fitness, ages=before.ages, ids=before.ids)

        def described(k: int) -> dict:
            return dict(id=int(before.ids[k]), fu=self.evaluated[int(before.ids[k])][1],
                        sigma=float(self.sigma[k]), age=int(before.ages[k]))

        for k in np.flatnonzero(ended & ~kept):
            rivals = np.flatnonzero(dominated[k])
            nearest = {"id": None, "fu": None, "sigma": None, "age": None, "ended": None}
            if rivals.size:
                j = rivals[np.lexsort((before.ids[rivals], fitness[rivals]))[0]]
                nearest = {**described(j), "ended": bool(ended[j])}
            self.log.add("endings", generation=self.generation,
                         **{f"holder_{key}": v for key, v in described(k).items()},
                         **{f"nearest_{key}": v for key, v in nearest.items()},
                         dominators=int(rivals.size), dominators_ended=int(ended[rivals].sum()),
                         holders_kept=int((ended & kept).sum()))


def _or_null(value: float) -> float | None:
    """A diagnostic as logged: None (a null) where it is undefined (NaN)."""
    return None if math.isnan(value) else value
