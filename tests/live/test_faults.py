"""The live server against bad input and faults: foreign hosts, unreadable requests, a long
training, people slow to open their pages (issue 20)."""

import http.client
import json
import logging
import threading
import time
from types import SimpleNamespace

import numpy as np
import pytest
from testdata import QUICK

from repro import store
from repro.algo import models
from repro.config import load_profile
from repro.experiment import Run
from repro.live import session, web
from repro.live.desk import Desk
from repro.live.realtime import LiveEnvironment

PAIR = {"pair": 1, "winner": 4}  # the right answer to the pair on the test desk's seat


def ask(port, method, path, body=None, *, host=None, kind="application/json"):
    """(status, JSON body or None) of a request to 127.0.0.1:port, with ``Host: host`` if given.

    An event stream's body is not read (it lasts as long as the run).
    """
    data = json.dumps(body).encode() if isinstance(body, dict) else body
    headers = {"Content-Type": kind, **({"Host": host} if host else {})}
    connection = http.client.HTTPConnection("127.0.0.1", port, timeout=30)
    try:
        connection.request(method, path, body=data, headers=headers)
        response = connection.getresponse()
        streamed = response.getheader("Content-Type", "").startswith("text/event-stream")
        text = b"" if streamed else response.read()
    finally:
        connection.close()
    try:
        return response.status, json.loads(text)
    except ValueError:
        return response.status, None


@pytest.fixture(scope="module")
def site():
    """A desk with one person's pair on it, served, with no run behind it."""
    desk = Desk([0], about={})
    handed = []
    desk.show(0, robots=[(4, [[0.0, 0.0]]), (2, [[0.0, 0.0]])],
              deliver=lambda *args: handed.append(args))
    sockets = web.listen(0)
    served = web.Site(desk, sockets=sockets)
    served.start()
    yield SimpleNamespace(desk=desk, handed=handed, port=web.port_of(sockets),
                          first=desk.view(0))
    served.close()


REQUESTS = [("GET", "/"), ("GET", "/user/0"), ("GET", "/user/0/view"),
            ("GET", "/user/0/events"), ("GET", "/static/page.js"),
            ("POST", "/user/0/answer")]


@pytest.mark.parametrize("host", ["evil.example", "evil.example:{port}", "localhost",
                                  "127.0.0.1:{other}", "127.0.0.1.evil.example:{port}",
                                  "localhost.evil.example:{port}"])
@pytest.mark.parametrize(("method", "path"), REQUESTS)
def test_a_request_to_another_host_is_refused_and_changes_nothing(site, host, method, path):
    host = host.format(port=site.port, other=site.port + 1)
    status, reply = ask(site.port, method, path, PAIR if method == "POST" else None, host=host)
    assert status == 421 and "127.0.0.1" in reply["error"]
    assert site.handed == [] and site.desk.view(0) == site.first


@pytest.mark.parametrize("name", ["127.0.0.1", "localhost", "[::1]", "LocalHost"])
def test_a_request_to_this_server_by_a_loopback_name_is_answered(site, name):
    host = f"{name}:{site.port}"
    assert ask(site.port, "GET", "/user/0/view", host=host) == (200, site.first)
    assert ask(site.port, "GET", "/static/page.js", host=host)[0] == 200


def test_only_port_80_may_go_unsaid():
    assert "localhost" in web.hosts(80) and "localhost:80" in web.hosts(80)
    assert "localhost" not in web.hosts(8000) and "[::1]:8000" in web.hosts(8000)


DEEP = 20_000  # 40 kB: past an answer's bound, read to its end (under web.READ_BYTES)
LONG = "1" * 5000
UNREADABLE = [  # an answer's body past web.ANSWER_BYTES is refused unread, 413 (round four)
    ("a deeply nested array", "/user/0/answer", b"[" * DEEP + b"]" * DEEP, 413),
    ("a deeply nested winner", "/user/0/answer",
     b'{"pair": 1, "winner": ' + b"[" * DEEP + b"]" * DEEP + b"}", 413),
    ("a nested array within the bound", "/user/0/answer", b"[" * 500 + b"]" * 500, 400),
    ("a winner of 5000 digits", "/user/0/answer", f'{{"pair": 1, "winner": {LONG}}}'.encode(),
     413),
    ("a winner of 900 digits", "/user/0/answer", f'{{"pair": 1, "winner": {LONG[:900]}}}'
     .encode(), 400),
    ("a user of 5000 digits: page", f"/user/{LONG}", None, 400),
    ("a user of 5000 digits: view", f"/user/{LONG}/view", None, 400),
    ("a user of 5000 digits: events", f"/user/{LONG}/events", None, 400),
    ("a user of 5000 digits: answer", f"/user/{LONG}/answer", json.dumps(PAIR).encode(), 400),
    ("a path out of static", "/static/../web.py", None, 404),
    ("an escaped path out of static", "/static/..%2fweb.py", None, 404),
]


@pytest.mark.parametrize(("label", "path", "body", "expected"), UNREADABLE,
                         ids=[case[0] for case in UNREADABLE])
def test_what_cannot_be_read_is_refused_without_an_error(site, caplog, label, path, body,
                                                         expected):
    with caplog.at_level(logging.WARNING):
        status, reply = ask(site.port, "GET" if body is None else "POST", path, body)
    assert status == expected, label
    if expected in (400, 413):
        assert reply["error"], label
    assert not [r for r in caplog.records if r.levelno >= logging.ERROR], label  # no traceback
    assert site.handed == [] and site.desk.view(0) == site.first


# -- the clock: a live session waits for its people's first answer -------------------------------

def test_a_held_clock_waits_for_the_next_call_and_goes_on_from_its_instant():
    env = LiveEnvironment(speed=1e9)  # far ahead of the wall clock: nothing is paced
    ran = []

    def server():
        yield env.timeout(10)
        env.hold()
        yield env.timeout(1_000_000)
        ran.append(("later", env.now))

    env.process(server())
    threading.Timer(0.5, env.submit, args=(lambda: ran.append(("call", env.now)),)).start()
    env.run(until=2_000_000)  # without the hold: over in a few ms, the call never run
    (call, at), later = ran
    assert (call, at) == ("call", 11)  # the first instant after the held one, at any speed
    assert later == ("later", 1_000_010)
    assert env.lag_s < 0.25  # the time held is not lag


def serving(config, run, users, *, speed, path):
    """A live session served in a thread of its own: (session, port, thread)."""
    sockets = web.listen(0)
    one = session.Session(config, run=run, users=users, speed=speed, path=path)
    thread = threading.Thread(target=session.serve, args=(one,), kwargs={"sockets": sockets})
    thread.start()
    return one, web.port_of(sockets), thread


def shown(port, user):
    """User ``user``'s view once a pair waits for her answer."""
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        view = ask(port, "GET", f"/user/{user}/view")[1]
        assert view["status"] != "ended", "the run ended before its people could answer"
        if view["status"] == "choose":
            return view
        time.sleep(0.02)
    raise AssertionError("no pair was shown in time")


def test_a_session_of_people_at_any_speed_waits_for_their_first_answer(tmp_path):
    """Allied, both people, far faster than they can open a page (the tester's case)."""
    config = load_profile(QUICK).replace(**{"run.duration_s": 30.0})
    path = tmp_path / "allied"
    _, port, thread = serving(config, Run.of(config, "allied", 0), ("human", "human"),
                              speed=1e6, path=path)
    try:
        shown(port, 1)
        time.sleep(0.2)  # without the hold the run ends well within this
        pair = shown(port, 0)["pair"]
        status, reply = ask(port, "POST", "/user/0/answer",
                            {"pair": pair["number"], "winner": pair["robots"][0]["id"]})
    finally:
        thread.join(timeout=120)
    assert (status, reply) == (200, {"answers": 1})
    answers = store.read_extras(path)["answers"].to_pylist()
    assert [(a["user"], a["pair"]) for a in answers] == [(0, 1)]
    assert store.read_run(path)["generations"].num_rows > 1


# -- the pages answer while the run trains a model -------------------------------------------------

def never_learnt(n=40, seed=0):
    """A table no model learns (controllers 0 and 1 look alike, one preferred): trains to its
    budget."""
    rng = np.random.default_rng(seed)
    features = rng.uniform(0.0, 1.0, size=(n, 6))
    features[1] = features[0]
    p = np.triu(rng.choice([-1, 1], size=(n, n)), 1)
    p[0, 1] = 1
    return features, p - p.T


def test_the_pages_answer_while_the_run_trains_a_model(tmp_path, monkeypatch):
    """The run's first training is made seconds long (a real training of its own first): every
    view asked meanwhile is answered in well under its length (before the fix, one waited for
    all of it)."""
    train, training = models.train_model, SimpleNamespace(started=threading.Event(),
                                                          done=threading.Event())

    def long_first(**kwargs):
        if not training.started.is_set():
            rng = np.random.default_rng(0)
            train(tables=[never_learnt(4)], config=kwargs["config"], rng=rng, max_updates=1)
            training.started.set()  # the kernel is loaded: what follows is in it, for seconds
            train(tables=[never_learnt()], config=kwargs["config"], rng=rng,
                  max_updates=12_000_000)
            training.done.set()
        return train(**kwargs)

    monkeypatch.setattr(models, "train_model", long_first)
    config = load_profile(QUICK).replace(**{"run.duration_s": 30.0})
    _, port, thread = serving(config, Run.of(config, "single", 0), ("human",), speed=1e6,
                              path=tmp_path / "single")
    try:
        pair = shown(port, 0)["pair"]
        assert ask(port, "POST", "/user/0/answer",
                   {"pair": pair["number"], "winner": pair["robots"][0]["id"]})[0] == 200
        assert training.started.wait(timeout=120)
        views = []
        while not training.done.is_set():
            start = time.monotonic()
            status = ask(port, "GET", "/user/0/view")[0]
            views.append((status, time.monotonic() - start))
    finally:
        thread.join(timeout=120)
    assert views, "nothing ran beside the training: it held the GIL throughout"
    assert all(status == 200 for status, _ in views)
    assert max(wait for _, wait in views) < 1.0, views
