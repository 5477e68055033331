"""The live server's real-time path, answered by a scripted person over HTTP (no browser)."""

import json
import shutil
import socket
import threading
import time
import urllib.error
import urllib.request
from types import SimpleNamespace

import pyarrow as pa
import pytest
from command_line import exit_code, naming, refused
from testdata import QUICK

from repro import store
from repro.cli import main
from repro.config import load_profile
from repro.experiment import Run
from repro.live import answers, session, web
from repro.live.answers import ANSWERS_SCHEMA
from repro.live.desk import Desk, Stale
from repro.live.realtime import LiveEnvironment, Stopped

USERS = ("human", "leftmost")  # opposing: a person as user 0, user 1's surrogate beside her
FILES = (*store.TABLES, "answers")


def request(url, body=None, *, content_type="application/json"):
    """(status, JSON body) of a GET, or of a POST of ``body`` (JSON unless bytes)."""
    data = body if body is None or isinstance(body, bytes) else json.dumps(body).encode()
    headers = {} if data is None else {"Content-Type": content_type}
    try:
        with urllib.request.urlopen(urllib.request.Request(url, data=data, headers=headers),
                                    timeout=30) as response:
            return response.status, json.load(response)
    except urllib.error.HTTPError as err:
        with err:
            return err.code, json.load(err)


def wrong_answers(base, view):
    """Post every kind of wrong answer to the pair in ``view``: (label, status, view after)."""
    n, ids = view["pair"]["number"], [r["id"] for r in view["pair"]["robots"]]
    answer = f"{base}/user/0/answer"
    cases = [
        ("not JSON", answer, b"{pair: 1", "application/json", 400),
        ("not sent as JSON", answer, {"pair": n, "winner": ids[0]}, "text/plain", 400),
        ("a list", answer, [n, ids[0]], "application/json", 400),
        ("no winner", answer, {"pair": n}, "application/json", 400),
        ("an extra key", answer, {"pair": n, "winner": ids[0], "user": 0}, "application/json",
         400),
        ("a text pair number", answer, {"pair": str(n), "winner": ids[0]}, "application/json",
         400),
        ("a boolean winner", answer, {"pair": n, "winner": True}, "application/json", 400),
        ("a robot not in the pair", answer, {"pair": n, "winner": max(ids) + 1000},
         "application/json", 400),
        ("a pair not asked yet", answer, {"pair": n + 1, "winner": ids[0]}, "application/json",
         409),
        ("a pair never asked", answer, {"pair": 0, "winner": ids[0]}, "application/json", 409),
        ("a surrogate's seat", f"{base}/user/1/answer", {"pair": n, "winner": ids[0]},
         "application/json", 404),
        ("no such user", f"{base}/user/7/answer", {"pair": n, "winner": ids[0]},
         "application/json", 404),
    ]
    results = []
    for label, url, body, kind, expected in cases:
        status, reply = request(url, body, content_type=kind)
        results.append((label, expected, status, reply, request(f"{base}/user/0/view")[1]))
    return results


def answer_as_rightmost(base, middle):
    """Answer every pair as a rightmost person would, trying wrong answers on the way."""
    seen = SimpleNamespace(refusals=[], accepted=[], late=[], first=None, repeats=[], last=None)
    deadline = time.monotonic() + 180
    while time.monotonic() < deadline:
        view = request(f"{base}/user/0/view")[1]
        if view["status"] == "ended":
            seen.last = view
            seen.after_end = request(f"{base}/user/0/answer", {"pair": 1, "winner": 0})
            return seen
        if view["status"] != "choose":
            time.sleep(0.02)
            continue
        pair = view["pair"]
        if seen.first is None:
            seen.first = view
            seen.refusals = wrong_answers(base, view)
        elif len(seen.repeats) == 1:  # the second pair is shown: the first is no longer asked
            seen.repeats.append(request(f"{base}/user/0/answer", seen.accepted[0][2]))
        winner = max(pair["robots"], key=lambda r: r["xy"][middle][0])["id"]
        body = {"pair": pair["number"], "winner": winner}
        status, reply = request(f"{base}/user/0/answer", body)
        if status == 200:
            seen.accepted.append((pair["number"], winner, body, reply["answers"]))
        else:
            seen.late.append((status, reply))
        if len(seen.accepted) == 1 and not seen.repeats:
            seen.repeats.append(request(f"{base}/user/0/answer", body))
    raise AssertionError("the live run did not end in time")


@pytest.fixture(scope="module")
def live(tmp_path_factory):
    config = load_profile(QUICK).replace(**{"run.duration_s": 60.0})
    run = Run.of(config, "opposing", 2)
    path = run.place(tmp_path_factory.mktemp("live"))
    sockets = web.listen(0)
    base = f"http://127.0.0.1:{web.port_of(sockets)}"
    addresses = {s.getsockname()[0] for s in sockets}
    one = session.Session(config, run=run, users=USERS, speed=20.0, path=path)
    out = {}
    thread = threading.Thread(target=lambda: out.update(tables=session.serve(one,
                                                                             sockets=sockets)))
    thread.start()
    try:
        seen = answer_as_rightmost(base, config.physics.middle_step)
    finally:
        thread.join(timeout=180)
    return SimpleNamespace(config=config, run=run, path=path, tables=out["tables"],
                           addresses=addresses, **vars(seen))


def test_the_pages_listen_on_the_loopback_only(live):
    assert live.addresses == {"127.0.0.1"}


@pytest.mark.parametrize("case", range(12))
def test_a_wrong_answer_is_refused_clearly_and_changes_nothing(live, case):
    label, expected, status, reply, after = live.refusals[case]
    assert (status, bool(reply.get("error"))) == (expected, True), label
    assert after == live.first, label  # the same pair, count and version: nothing changed


def test_a_second_answer_and_an_answer_to_a_past_pair_are_stale(live):
    assert len(live.repeats) == 2
    (dup_status, dup), (past_status, past) = live.repeats
    # sent at once after the first; the server may have shown the next pair meanwhile
    assert dup_status == 409 and ("pair 1 is answered already" in dup["error"]
                                  or "pair 1 is not asked" in dup["error"])
    assert past_status == 409 and "pair 1 is not asked" in past["error"]


def test_after_the_end_answers_are_refused_and_the_page_says_it_ended(live):
    status, reply = live.after_end
    assert status == 409 and "ended" in reply["error"]
    assert live.last["status"] == "ended" and str(live.path) in live.last["note"]
    assert all(status == 409 for status, _ in live.late)  # overtaken by the end, if any


def test_each_accepted_answer_is_in_the_run_once_and_nothing_else(live):
    answers = store.read_extras(live.path)["answers"].to_pylist()
    assert len(live.accepted) >= 3
    assert [(a["pair"], a["winner_id"]) for a in answers] == [
        (pair, winner) for pair, winner, _, _ in live.accepted]
    assert [count for *_, count in live.accepted] == list(range(1, len(answers) + 1))
    assert live.last["answers"] == len(answers)
    read = [a for a in answers if a["read_us"] is not None]
    assert len(read) >= len(answers) - 1  # only the last can be overtaken by the end
    assert all(a["time_us"] <= a["read_us"] for a in read)
    assert len({a["time_us"] for a in answers}) == len(answers)
    prefs = [p for p in live.tables["preferences"].to_pylist() if p["user"] == 0]
    assert [(p["time_s"], p["winner_id"]) for p in prefs] == [
        (a["time_us"] / 1e6, a["winner_id"]) for a in read]


def test_surrogates_keep_answering_beside_the_person(live):
    users = live.tables["preferences"].column("user").to_pylist()
    assert users.count(1) >= 2 and users.count(0) >= 3
    assert store.read_provenance(live.path)["users"] == "human,leftmost"


def test_the_run_goes_at_its_speed(live):
    timing = store.read_timing(live.path)
    assert timing["wall_s"] >= live.config.run.duration_s / 20.0


@pytest.mark.slow
def test_replay_of_the_live_run_gives_the_same_bytes(live, tmp_path, capsys):
    assert main(["replay", str(live.path)]) == 0
    assert capsys.readouterr().out.strip() == "identical"
    tables, _ = answers.replay(live.config, run=live.run, users=USERS,
                               answers=store.read_extras(live.path)["answers"])
    again = tmp_path / "again"
    store.write_run(again, tables, provenance=store.read_provenance(live.path), timing={})
    for name in FILES:
        assert (again / f"{name}.parquet").read_bytes() == \
            (live.path / f"{name}.parquet").read_bytes(), name


def test_replay_notices_a_changed_answer(live, tmp_path, capsys):
    tables = {name: t.replace_schema_metadata(None) for name, t in
              {**store.read_run(live.path), **store.read_extras(live.path)}.items()}
    rows = tables["answers"].to_pylist()
    first = rows[0]
    first["winner_id"] = first["against_id"] if first["winner_id"] == first["new_id"] \
        else first["new_id"]
    tables["answers"] = pa.Table.from_pylist(rows, schema=ANSWERS_SCHEMA)
    copy = tmp_path / "changed"
    store.write_run(copy, tables, provenance=store.read_provenance(live.path), timing={})
    assert main(["replay", str(copy)]) == 1
    assert capsys.readouterr().out.startswith("differs: ")


def test_a_live_run_without_its_answers_is_one_line_and_exit_2(live, tmp_path, capsys):
    copy = tmp_path / "no-answers"
    shutil.copytree(live.path, copy)
    (copy / "answers.parquet").unlink()
    assert main(["replay", str(copy)]) == 2
    refused(capsys, copy, "answers.parquet")


# -- without people: the same server in real time is the simulated one -------------------------

@pytest.fixture(scope="module")
def simulated(tmp_path_factory):
    root = tmp_path_factory.mktemp("simulated")
    assert main(["run", "--profile", str(QUICK), "--root", str(root), "--condition", "single",
                 "--seed", "5", "--duration", "15"]) == 0
    return next(root.glob("quick/*/single/seed=0005"))


@pytest.mark.parametrize("speed", [1e6, 10.0], ids=["unpaced", "paced"])
def test_real_time_without_people_gives_the_bytes_of_repro_run(simulated, speed, tmp_path):
    config = load_profile(QUICK).replace(**{"run.duration_s": 15.0})
    path = tmp_path / "rt"
    one = session.Session(config, run=Run.of(config, "single", 5), users=("rightmost",),
                          speed=speed, path=path)
    session.serve(one, sockets=web.listen(0))
    assert sorted(p.name for p in path.glob("*.parquet")) == sorted(
        f"{name}.parquet" for name in store.TABLES)
    for name in store.TABLES:
        assert (path / f"{name}.parquet").read_bytes() == \
            (simulated / f"{name}.parquet").read_bytes(), name
    if speed == 10.0:  # paced by the cost model: 15 virtual s take 1.5 wall s at least
        assert store.read_timing(path)["wall_s"] >= 1.5


def test_serve_at_machine_speed_from_the_command_line(simulated, tmp_path, capsys):
    assert main(["serve", "--profile", str(QUICK), "--root", str(tmp_path), "--condition",
                 "single", "--user", "rightmost", "--seed", "5", "--duration", "15",
                 "--speed", "machine", "--port", "0"]) == 0
    assert "machine speed" in capsys.readouterr().err
    path = next(tmp_path.glob("quick/*/single/seed=0005"))
    for name in store.TABLES:
        assert (path / f"{name}.parquet").read_bytes() == \
            (simulated / f"{name}.parquet").read_bytes(), name


# -- the real-time environment ------------------------------------------------------------------

def test_calls_from_another_thread_run_alone_between_events_in_order():
    env = LiveEnvironment(speed=1.0)
    ticks, ran = [], []

    def ticker():
        while True:
            ticks.append(env.now)
            yield env.timeout(2000)

    def submit():
        for k in range(10):
            time.sleep(0.012)
            env.submit(lambda k=k: ran.append((k, env.now)))

    env.process(ticker())
    thread = threading.Thread(target=submit)
    thread.start()
    env.run(until=300_000)
    thread.join()
    times = [at for _, at in ran]
    assert [k for k, _ in ran] == list(range(10))
    assert all(a < b for a, b in zip(times, times[1:], strict=False))
    assert not set(times) & set(ticks)
    assert times[-1] - times[0] > 50_000  # placed near their wall clock times, not bunched


def test_a_call_waits_for_an_instant_of_its_own():
    env = LiveEnvironment(speed=1e9)  # far ahead of the clock: as late in each gap as it can

    def crowded():
        for _ in range(50):
            yield env.timeout(1)  # adjacent microseconds: no room between them
        yield env.timeout(1000)

    ran = []
    env.process(crowded())
    env.submit(lambda: ran.append(env.now))
    env.run(until=5000)
    assert ran == [1049]  # the first gap with room: (50, 1050)


def test_stop_from_another_thread_ends_the_run_at_once():
    env = LiveEnvironment(speed=1.0)

    def sleeper():
        yield env.timeout(10_000_000)

    env.process(sleeper())
    threading.Timer(0.05, env.stop).start()
    start = time.monotonic()
    with pytest.raises(Stopped):
        env.run(until=20_000_000)
    assert time.monotonic() - start < 5


@pytest.mark.parametrize("speed", [0.0, -1.0, float("inf"), float("nan")])
def test_a_bad_speed_is_refused(speed):
    with pytest.raises(ValueError, match=naming("speed", repr(speed))):
        LiveEnvironment(speed=speed)


# -- the desk -------------------------------------------------------------------------------------

def test_an_answer_counts_once_it_entered_the_queue_and_the_end_overtakes_the_rest():
    desk = Desk([0], about={})
    handed = []
    desk.show(0, robots=[(4, []), (2, [])], deliver=lambda *args: handed.append(args))
    counted = desk.answer(0, pair=1, winner=2)
    with pytest.raises(Stale, match="pair 1 is answered already"):
        desk.answer(0, pair=1, winner=4)
    (pair, new_won, _, entered), = handed
    assert (pair, new_won, desk.view(0)["answers"], desk.view(0)["status"]) == (1, False, 0,
                                                                                "wait")
    entered()
    assert counted.result(timeout=1) == 1 and desk.view(0)["answers"] == 1
    desk.show(0, robots=[(5, []), (2, [])], deliver=lambda *args: None)
    late = desk.answer(0, pair=2, winner=5)
    desk.end("over")
    with pytest.raises(Stale, match="not used"):
        late.result(timeout=1)
    assert desk.view(0)["answers"] == 1 and desk.view(0)["status"] == "ended"
    with pytest.raises(Stale, match="ended"):
        desk.answer(0, pair=2, winner=5)


# -- the command line -----------------------------------------------------------------------------

def test_machine_speed_is_the_cost_models_evaluation_over_this_machines(monkeypatch):
    from repro import evaluations

    config = load_profile(QUICK)
    monkeypatch.setattr(evaluations.physics, "evaluate_many",
                        lambda weights, physics: time.sleep(0.02 * len(weights)))
    speed = session.machine_speed(config, evaluations.Evaluations())
    assert 0.6 * config.cost.evaluation_s / 0.02 < speed <= config.cost.evaluation_s / 0.02


def test_serve_has_help(capsys):
    assert exit_code(["serve", "--help"]) == 0
    out = capsys.readouterr().out
    assert "127.0.0.1" in out and "--speed" in out and "--user" in out


@pytest.mark.parametrize(("argv", "named"), [
    (["--condition", "allied", "--user", "human"], ["--user", "human"]),
    (["--condition", "opposing", "--user", "human", "rightmost"], ["--user", "rightmost"]),
    (["--condition", "single", "--user", "robot"], ["--user", "robot"]),
    (["--condition", "single", "--speed", "fast"], ["--speed", "'fast'"]),
    (["--condition", "single", "--speed", "0"], ["--speed", "0"]),
    (["--condition", "single", "--port", "70000"], ["--port", "70000"]),
    (["--condition", "crowd"], ["--condition", "'crowd'"]),
])
def test_bad_serve_input_is_one_line_and_exit_2(argv, named, tmp_path, capsys):
    assert exit_code(["serve", "--root", str(tmp_path), *argv]) == 2
    refused(capsys, *named)
    assert not any(tmp_path.iterdir())


def test_a_port_in_use_is_one_line_before_any_run(tmp_path, capsys):
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        assert exit_code(["serve", "--profile", str(QUICK), "--root", str(tmp_path),
                          "--condition", "single", "--port", str(port)]) == 2
    refused(capsys, f"127.0.0.1:{port}")
    assert not any(tmp_path.iterdir())


def test_serve_keeps_a_complete_run_without_force(live, capsys):
    root = live.path.parents[3]
    before = (live.path / "answers.parquet").read_bytes()
    assert exit_code(["serve", "--profile", str(QUICK), "--root", str(root), "--condition",
                      "opposing", "--seed", "2", "--duration", "60", "--port", "0"]) == 2
    refused(capsys, live.path, "--force")
    assert (live.path / "answers.parquet").read_bytes() == before
