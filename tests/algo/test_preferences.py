import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from repro.algo.preferences import UserTable, first_pairs, pick_newcomer

F = np.zeros(6)


def insert(table, new, value, asked=None):
    """Insert controller ``new``, answering by the hidden ``value`` map; return the ids asked."""
    asked = [] if asked is None else asked
    against = table.start_insertion(new, F)
    while against is not None:
        asked.append(against)
        against = table.record(new_won=value[new] > value[against])
    return asked


def build(n):
    """A table of controllers 0..n-1 whose hidden order is their id (higher id preferred)."""
    table = UserTable()
    value = {i: i for i in range(n)}
    for i in range(n):
        insert(table, i, value)
    return table, value


def assert_total_order(p, value_of=None):
    n = p.shape[0]
    off = ~np.eye(n, dtype=bool)
    assert (np.diag(p) == 0).all() and (p[off] != 0).all()  # complete
    assert (p == -p.T).all()  # antisymmetric
    wins = (p == 1).astype(int)
    assert not ((wins @ wins > 0) & (p != 1)).any()  # transitive: i>j>k implies i>k
    if value_of is not None:
        expected = np.sign(value_of[:, None] - value_of[None, :])
        assert (p == expected).all()


def test_n1_one_question_and_both_cells():
    table = UserTable()
    assert table.start_insertion(10, F) is None  # empty archive: just added
    assert table.start_insertion(11, F) == 10
    assert table.pending == 11 and table.asking == 10
    assert table.record(new_won=True) is None
    assert table.pending is None and table.questions == 1
    assert table.table.tolist() == [[0, -1], [1, 0]]


def test_n2_top_then_bottom():
    table, value = build(2)  # scores: 0 -> -1, 1 -> +1
    value[2] = 0.5
    assert insert(table, 2, value) == [1, 0]  # highest score first, then the lowest
    assert table.scores().tolist() == [-2, 2, 0]


def test_n2_win_against_top_infers_the_rest():
    table, value = build(2)
    value[2] = 9
    before = table.known_entries()
    assert insert(table, 2, value) == [1]  # best case: one question
    assert table.known_entries() - before == 4  # the asked relation and one inferred, 2 cells each
    assert table.table[2].tolist() == [1, 1, 0]


def test_n3_order_of_questions():
    table, value = build(3)  # scores -2, 0, 2
    value[3] = 0.5  # between 0 and 1
    assert insert(table, 3, value) == [2, 0, 1]  # top, bottom, then the middle score (0)


def test_n8_order_of_questions():
    table, value = build(8)  # scores -7, -5, ..., 7 for ids 0..7
    value[8] = 4.5  # beats 0..4, loses to 5..7
    # top 7, bottom 0; middle of (-7, 7) is 0: ids 3 (-1) and 4 (+1) tie, the lower score goes;
    # after winning against 3: middle of (-1, 7) is 3 -> id 5; then middle of (-1, 3) -> id 4.
    assert insert(table, 8, value) == [7, 0, 3, 5, 4]
    assert_total_order(table.table, np.array([*range(8), 4.5]))


def test_n6_exceeds_the_papers_rounded_bound():
    table, value = build(6)  # scores -5, -3, -1, 1, 3, 5
    value[6] = 3.5
    asked = insert(table, 6, value)
    assert asked == [5, 0, 2, 3, 4]
    assert len(asked) == 5 > 2 + math.log2(6)  # the paper's "2 + log2 n" is not an upper bound
    assert len(asked) == 2 + math.ceil(math.log2(6 - 1))


def bound(n_old):
    return 1 if n_old == 1 else 2 + math.ceil(math.log2(n_old - 1))


@settings(max_examples=150, deadline=None)
@given(st.lists(st.integers(-1000, 1000), min_size=1, max_size=24, unique=True),
       st.randoms(use_true_random=False))
def test_any_order_any_sequence(values, random):
    ids = list(range(len(values)))
    random.shuffle(ids)  # the insertion sequence
    value = dict(enumerate(values))
    table = UserTable()
    for k, new in enumerate(ids):
        asked = insert(table, new, value)
        if k:
            assert 1 <= len(asked) <= bound(k)
            assert len(set(asked)) == len(asked)  # never the same controller twice
        features, p = table.complete()
        assert p.shape == (k + 1, k + 1)
        assert_total_order(p, np.array([value[i] for i in table.ids], dtype=float))


@settings(max_examples=100, deadline=None)
@given(st.lists(st.booleans(), min_size=1, max_size=200))
def test_any_answers_give_a_total_order(answers):
    table = UserTable()
    answers = iter(answers)
    for new in range(15):
        against = table.start_insertion(new, F)
        while against is not None:
            against = table.record(new_won=next(answers, True))
        assert_total_order(table.table)
        n = len(table)
        assert sorted(table.scores().tolist()) == list(range(1 - n, n, 2))


def test_complete_leaves_out_the_pending_controller():
    table = UserTable()
    table.start_insertion(1, np.arange(6.0))
    table.start_insertion(2, np.ones(6))
    assert table.pending == 2 and table.complete()[1].shape == (1, 1)
    table.record(new_won=True)
    table.start_insertion(3, np.full(6, 2.0))
    features, p = table.complete()
    assert features.tolist() == [list(range(6)), [1.0] * 6]
    assert p.shape == (2, 2)
    table.record(new_won=False)
    table.record(new_won=False)
    assert table.complete()[1].shape == (3, 3)


def test_malformed_use_is_an_error():
    table = UserTable()
    with pytest.raises(RuntimeError):
        table.record(new_won=True)
    table.start_insertion(1, F)
    with pytest.raises(ValueError, match="already"):
        table.start_insertion(1, F)
    with pytest.raises(ValueError, match="features"):
        table.start_insertion(2, np.full(6, np.nan))
    with pytest.raises(ValueError, match="features"):
        table.start_insertion(2, np.zeros(5))
    table.start_insertion(2, F)
    with pytest.raises(RuntimeError, match="still being inserted"):
        table.start_insertion(3, F)


def test_first_pairs_from_the_front_then_the_population():
    population = [7, 3, 9, 1, 5, 2]
    assert first_pairs(ranked_front_ids=[9, 1, 5, 2, 7], ranked_population_ids=population,
                       n_users=2) == [(9, 1), (5, 2)]
    assert first_pairs(ranked_front_ids=[9, 5], ranked_population_ids=population,
                       n_users=2) == [(9, 5), (7, 3)]
    assert first_pairs(ranked_front_ids=[9], ranked_population_ids=population,
                       n_users=1) == [(9, 7)]


def test_first_pairs_errors():
    with pytest.raises(ValueError, match="n_users"):
        first_pairs(ranked_front_ids=[1], ranked_population_ids=[1, 2], n_users=0)
    with pytest.raises(ValueError, match="need 4"):
        first_pairs(ranked_front_ids=[1], ranked_population_ids=[1, 2, 3], n_users=2)
    with pytest.raises(ValueError, match="front id"):
        first_pairs(ranked_front_ids=[8], ranked_population_ids=[1, 2], n_users=1)


def test_pick_newcomer_skips_everything_seen():
    assert pick_newcomer(ranked_population_ids=[4, 8, 6], seen={4, 1}) == 8
    assert pick_newcomer(ranked_population_ids=[4, 8], seen={4, 8}) is None
