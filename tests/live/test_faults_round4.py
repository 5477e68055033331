"""Bad input and faults, round four (issue 54), of live runs: recorded answers that cannot be
replayed, request bodies no answer needs. Each is one line (exit 2) or a clear refusal."""

import datetime

import pyarrow as pa
import pytest
import simpy
from command_line import naming

from repro.events.clients import Query
from repro.live.answers import ANSWERS_SCHEMA, AnswerLog, Recorded, ReplayError

WHEN = datetime.datetime(2026, 1, 1, tzinfo=datetime.UTC)


def _recorded(**change):
    row = {"user": 0, "pair": 1, "new_id": 5, "against_id": 3, "winner_id": 5,
           "time_us": 2_000_000, "read_us": None, "wall_time": WHEN, **change}
    env = simpy.Environment()
    return Recorded(env, answers=pa.Table.from_pylist([row], schema=ANSWERS_SCHEMA),
                    log=AnswerLog(env))


@pytest.mark.parametrize("column", ["time_us", "winner_id", "new_id", "pair", "wall_time"])
def test_a_recorded_answer_without_a_value_is_refused_by_name(column):
    with pytest.raises(ReplayError, match=naming(column, "null")):
        _recorded(**{column: None}).choose(Query(0, 5, 3, None, None))


def test_a_recorded_answer_read_by_no_server_is_an_answer():
    assert _recorded(read_us=None).choose(Query(0, 5, 3, None, None)) is not None


def test_a_recorded_winner_outside_its_pair_is_refused():
    with pytest.raises(ReplayError, match=naming("pair 1", "winner", 7)):
        _recorded(winner_id=7).choose(Query(0, 5, 3, None, None))
