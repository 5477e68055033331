"""Preference tables: binary-search insertion with transitive inference, and pair choice (3.3.2).

One :class:`UserTable` per user holds her archive (controller ids in the order shown, with
their user-model features) and the table ``P`` (int8, n x n): ``P[i, j] = 1`` if controller i
was preferred to j, ``-1`` if j was preferred to i, ``0`` on the diagonal or while unknown.

Inserting a new controller c' (paper 3.3.2): each controller already in the table has a score,
the number of times it was preferred minus the number of times it was not (fixed for the
whole insertion). If c' beats c_i, it is taken to beat every controller scored ``<= score(c_i)``;
if c_i beats c', every controller scored ``>= score(c_i)`` beats c'. Only unknown entries are
filled (an answer never overwrites one). The questions go: the highest score first, then the
lowest, then repeatedly the unknown controller whose score is closest to the middle of the
interval still possible for c' (between the best controller c' beat and the worst that beat
it); of two equally close, the lower score. Because a question is only ever asked about an
unknown relation, every completed table is a strict total order, whatever the answers.

Question counts: 1 for a table of one, at most ``2 + ceil(log2(n - 1))`` for n >= 2 controllers
in the table. The paper's "2 + log2 n" is this bound rounded down and is exceeded by one
question for some n (n = 6: 5 questions; see the tests).

Cross-user policy: :func:`first_pairs` and :func:`pick_newcomer`. A pair (a, b) for a user
whose archive is empty means: ``start_insertion(a)`` (just added, no question), then
``start_insertion(b)``, whose first question is against a.
"""

from __future__ import annotations

from collections.abc import Collection, Mapping, Sequence

import numpy as np

from repro.behavior import N_FEATURES


class UserTable:
    """One user's archive and preference table, with at most one insertion in progress."""

    def __init__(self, width: int = N_FEATURES) -> None:
        """An empty archive of controllers described by ``width`` features each."""
        self._ids: list[int] = []
        self._features = np.zeros((0, width))
        self._p = np.zeros((0, 0), dtype=np.int8)
        self._pending: int | None = None  # index of the controller being inserted
        self._against: int | None = None  # index of the controller it is being compared with
        self._scores = np.zeros(0)  # scores of the complete part, fixed during an insertion
        self._asked = 0

    def __len__(self) -> int:
        return len(self._ids)

    def __contains__(self, controller_id: object) -> bool:
        return controller_id in self._ids

    @property
    def ids(self) -> tuple[int, ...]:
        """The archive's controller ids, in the order shown."""
        return tuple(self._ids)

    @property
    def table(self) -> np.ndarray:
        """A copy of the whole table P, the controller being inserted included."""
        return self._p.copy()

    @property
    def pending(self) -> int | None:
        """The id of the controller being inserted, or None."""
        return None if self._pending is None else self._ids[self._pending]

    @property
    def asking(self) -> int | None:
        """The id the pending controller is being compared with, or None."""
        return None if self._against is None else self._ids[self._against]

    @property
    def questions(self) -> int:
        """How many questions the current (or last) insertion has asked."""
        return self._asked

    def known_entries(self) -> int:
        """Count the known (non-zero) cells of P; each relation is two cells."""
        return int(np.count_nonzero(self._p))

    def scores(self) -> np.ndarray:
        """Each complete controller's times preferred minus times not (paper 3.3.2)."""
        n = self._n_complete
        return self._p[:n, :n].sum(axis=1, dtype=np.int64)

    def complete(self) -> tuple[np.ndarray, np.ndarray]:
        """Return the fully evaluated subset: all but a controller being inserted.

        Returns:
            Copies of the features and the table of every controller whose relation to every
            other is known; n is ``len(self)`` minus one while an insertion is in progress.

        """
        n = self._n_complete
        return self._features[:n].copy(), self._p[:n, :n].copy()

    @property
    def _n_complete(self) -> int:
        return len(self._ids) if self._pending is None else self._pending

    def start_insertion(self, controller_id: int, features: np.ndarray) -> int | None:
        """Add a controller to the archive and start inserting it into the table.

        Args:
            controller_id: its id; not already in the archive.
            features: (F,) its user-model features (:mod:`repro.algo.features`).

        Returns:
            The id to compare it with first (the highest score), or None if the archive was
            empty: the controller is then simply added and the table is complete.

        Raises:
            RuntimeError: if an insertion is already in progress.
            ValueError: for a known id or malformed features.

        """
        if self._pending is not None:
            raise RuntimeError(f"controller {self.pending} is still being inserted")
        controller_id = int(controller_id)
        if controller_id in self._ids:
            raise ValueError(f"controller {controller_id} is already in this user's archive")
        features = np.asarray(features, dtype=np.float64)
        width = self._features.shape[1]
        if features.shape != (width,) or not np.isfinite(features).all():
            raise ValueError(f"features must be {width} finite numbers, got {features!r}")
        n = len(self._ids)
        self._scores = self.scores()
        self._ids.append(controller_id)
        self._features = np.vstack([self._features, features])
        p = np.zeros((n + 1, n + 1), dtype=np.int8)
        p[:n, :n] = self._p
        self._p = p
        self._asked = 0
        if n == 0:
            return None
        self._pending = n
        self._against = int(np.argmax(self._scores))  # the first of equal maxima
        self._asked = 1
        return self._ids[self._against]

    def record(self, *, new_won: bool) -> int | None:
        """Record the user's answer to the current question and infer what it implies.

        Args:
            new_won: whether the controller being inserted was preferred.

        Returns:
            The id to compare it with next, or None once all its relations are known (the
            insertion is then finished and the table complete).

        Raises:
            RuntimeError: if no question is open.

        """
        if self._pending is None or self._against is None:
            raise RuntimeError("no question is open: start an insertion first")
        new, s = self._pending, self._scores
        pivot = s[self._against]
        implied = (s <= pivot) if new_won else (s >= pivot)
        unknown = self._p[new, :new] == 0
        fill = implied & unknown
        sign = 1 if new_won else -1
        self._p[new, :new][fill] = sign
        self._p[:new, new][fill] = -sign
        still = np.flatnonzero(self._p[new, :new] == 0)
        if still.size == 0:
            self._pending = self._against = None
            return None
        self._against = self._next_question(still)
        self._asked += 1
        return self._ids[self._against]

    def abandon(self) -> int:
        """Drop the controller being inserted (its user skipped a question); return its id.

        The table is as it was before :meth:`start_insertion`: every relation inferred for it
        goes with it.

        Raises:
            RuntimeError: if no insertion is in progress.

        """
        if self._pending is None:
            raise RuntimeError("no insertion is in progress")
        dropped = self._ids.pop()
        self._features = self._features[:-1]
        self._p = self._p[:-1, :-1].copy()
        self._pending = self._against = None
        return dropped

    def _next_question(self, unknown: np.ndarray) -> int:
        """Pick the second question (the lowest score) or a later one (closest to the middle)."""
        new, s = self._pending, self._scores
        if self._asked == 1:
            return int(unknown[np.argmin(s[unknown])])
        row = self._p[new, :new]
        lo = s[row == 1].max(initial=s.min() - 2)
        hi = s[row == -1].min(initial=s.max() + 2)
        middle = (lo + hi) / 2.0
        distance = np.abs(s[unknown] - middle)
        ties = unknown[distance == distance.min()]
        return int(ties[np.argmin(s[ties])])


def first_pairs(*, ranked_front_ids: Sequence[int], ranked_population_ids: Sequence[int],
                n_users: int) -> list[tuple[int, int]]:
    """Make each user's first pair from the best four of the Pareto front (paper 3.3.2).

    User 0 compares the 1st with the 2nd, user 1 the 3rd with the 4th (and user k, in a
    crowd, the (2k+1)th with the (2k+2)th). If the front holds fewer controllers than needed,
    the rest are the fittest others of the population. With one user, only the first pair is
    made.

    Args:
        ranked_front_ids: the front's ids, fittest first.
        ranked_population_ids: the whole population's ids, fittest first.
        n_users: how many users (1 or more).

    Returns:
        One (a, b) pair per user: a is added to her archive, then b inserted against it.

    Raises:
        ValueError: for n_users below 1, a front id not in the population, or a population
            too small to give every user two controllers.

    """
    if isinstance(n_users, bool) or not isinstance(n_users, int) or n_users < 1:
        raise ValueError(f"n_users must be a whole number >= 1, got {n_users!r}")
    population = [int(c) for c in ranked_population_ids]
    front = [int(c) for c in ranked_front_ids]
    if not set(front) <= set(population):
        raise ValueError("every front id must be in the population")
    picks = list(dict.fromkeys(front + population))[: 2 * n_users]
    if len(picks) < 2 * n_users:
        raise ValueError(f"{n_users} users need {2 * n_users} controllers, "
                         f"the population has {len(picks)}")
    return [(picks[2 * u], picks[2 * u + 1]) for u in range(n_users)]


def pick_in_order(*, population_ids: Sequence[int], fu: Mapping[int, float],
                  excluded: Collection[int]) -> int | None:
    """The original's pick (``Genome_Get_Best_But_Not``): the first fit controller in order.

    The first controller in population order that is not ``excluded`` and whose fu differs
    from every excluded controller's.

    The population's order is the last sort's (survivors best first, then the children, then
    the random genome), so this is the best survivor of the previous generation's ranking.

    Args:
        population_ids: the population's ids in population order.
        fu: the unscaled fitness of every id of the population and of ``excluded``.
        excluded: the ids already in a user's archive (or otherwise ruled out).

    Returns:
        Its id, or None if no controller qualifies.

    """
    taken = {fu[int(c)] for c in excluded}
    return next((int(c) for c in population_ids
                 if int(c) not in excluded and fu[int(c)] not in taken), None)


def pick_newcomer(*, ranked_population_ids: Sequence[int], seen: Collection[int]) -> int | None:
    """Pick the fittest controller of the population that no user has seen (paper 3.3.2).

    Args:
        ranked_population_ids: the population's ids, fittest first.
        seen: every id in any user's archive (so a user never sees her peer's controllers).

    Returns:
        Its id, or None if every controller of the population has been seen; the caller then
        keeps the user waiting and asks again after the next generation.

    """
    return next((int(c) for c in ranked_population_ids if int(c) not in seen), None)
