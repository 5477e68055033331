"""Bad input and faults, round four (issue 54), of live runs: recorded answers that cannot be
replayed, request bodies no answer needs. Each is one line (exit 2) or a clear refusal."""

import contextlib
import datetime
import json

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


# -- request bodies: bounded, an answer's by web.ANSWER_BYTES ----------------------------------

@pytest.fixture(scope="module")
def site():
    """A desk with one person's pair on it, served, with no run behind it."""
    import threading
    from types import SimpleNamespace

    from repro.live import web
    from repro.live.desk import Desk

    desk = Desk([0], about={})
    handed = []

    def deliver(*args):  # the answer is handed on, and enters the run's queue at once
        handed.append(args)
        threading.Thread(target=args[-1]).start()

    desk.show(0, robots=[(4, [[0.0, 0.0]]), (2, [[0.0, 0.0]])], deliver=deliver)
    sockets = web.listen(0)
    served = web.Site(desk, sockets=sockets)
    served.start()
    yield SimpleNamespace(desk=desk, handed=handed, port=web.port_of(sockets),
                          first=desk.view(0))
    served.close()


def _send(port, head: bytes, body: bytes = b"") -> bytes:
    """What the server replies to ``head`` (and ``body``) until it closes, or 30 s pass.

    Only what is given is sent: a body declared longer than it is never comes.
    """
    import socket

    with socket.create_connection(("127.0.0.1", port), timeout=30) as connection:
        connection.sendall(head + body)
        connection.shutdown(socket.SHUT_WR) if not body and b"chunked" in head else None
        reply = b""
        with contextlib.suppress(TimeoutError, ConnectionResetError):
            while chunk := connection.recv(65536):
                reply += chunk
                if b"\r\n\r\n" in reply and reply.startswith(b"HTTP/1.1 413"):
                    break
    return reply


def _head(port, method="POST", path="/user/0/answer", **headers) -> bytes:
    lines = [f"{method} {path} HTTP/1.1", f"Host: 127.0.0.1:{port}",
             "Content-Type: application/json",
             *(f"{k.replace('_', '-')}: {v}" for k, v in headers.items())]
    return ("\r\n".join(lines) + "\r\n\r\n").encode()


@pytest.mark.parametrize("length", [90 * 2**20, 10**30])
def test_an_answer_declared_larger_than_its_bound_is_refused_unread(site, length):
    """Four 90 MB posts once took the server from 256 MB to 990 MB: each was read whole."""
    reply = _send(site.port, _head(site.port, Content_Length=length), b'{"pair": 1, ')
    assert reply.startswith(b"HTTP/1.1 413 "), reply[:200]
    assert b"at most 1024 bytes" in reply
    assert site.handed == [] and site.desk.view(0) == site.first


def test_an_answer_past_its_bound_but_small_is_read_and_refused_with_a_reason(site):
    body = b'{"pair": 1, "winner": 4, "pad": "' + b"x" * 3000 + b'"}'
    reply = _send(site.port, _head(site.port, Content_Length=len(body)), body)
    assert reply.startswith(b"HTTP/1.1 413 ") and b"at most 1024 bytes" in reply, reply[:300]
    assert site.handed == []


@pytest.mark.parametrize(("size", "status"), [(3000, b"413"), (200_000, b"400")])
def test_a_chunked_answer_is_bounded_as_it_comes(site, size, status):
    chunk = b"x" * 1000
    body = b"".join(b"%x\r\n%s\r\n" % (len(chunk), chunk) for _ in range(size // 1000))
    reply = _send(site.port, _head(site.port, Transfer_Encoding="chunked"), body + b"0\r\n\r\n")
    assert reply.startswith(b"HTTP/1.1 " + status), reply[:200]
    assert (b"at most 1024 bytes" in reply) == (status == b"413")  # past READ_BYTES: unread
    assert site.handed == []


def test_a_body_sent_to_another_route_is_not_read_past_the_bound(site):
    reply = _send(site.port, _head(site.port, "GET", "/user/0/view", Content_Length=90 * 2**20),
                  b"x" * 1000)
    assert reply.startswith(b"HTTP/1.1 400 "), reply[:200]


@pytest.mark.parametrize("length", ["abc", "-5", "1" * 5000])
def test_a_malformed_length_is_refused_without_an_error(site, caplog, length):
    import logging

    with caplog.at_level(logging.WARNING):
        reply = _send(site.port, _head(site.port, Content_Length=length), b"{}")
    assert reply.startswith((b"HTTP/1.1 400 ", b"HTTP/1.1 413 ")), reply[:200]
    assert not [r for r in caplog.records if r.levelno >= logging.ERROR]


def test_an_answer_within_the_bound_still_counts(site):
    body = b'{"pair": 1,    "winner": 4}'
    reply = _send(site.port, _head(site.port, Content_Length=len(body), Connection="close"),
                  body)
    assert reply.startswith(b"HTTP/1.1 200 "), reply[:300]
    assert len(site.handed) == 1


# -- the page: an event stream refused is opened again (page.js, in node) ----------------------

HARNESS = r"""
const fs = require("fs"), vm = require("vm");
const elements = {};
const element = (id) => elements[id] ??= {textContent: "", dataset: {}, disabled: false,
  addEventListener() {}, getContext() { return null; }};
const timers = [], waits = [], streams = [];
class EventSource {
  constructor(url) { this.url = url; this.readyState = 0; streams.push(this); }
  close() { this.readyState = 2; }
}
EventSource.CLOSED = 2;
const scope = {location: {pathname: "/user/0"}, document: {getElementById: element, body: {}},
  EventSource, setTimeout: (f, ms) => { timers.push(f); waits.push(ms); },
  requestAnimationFrame() {}, performance: {now: () => 0}, fetch() {}, console, Math, JSON,
  Number};
vm.runInNewContext(fs.readFileSync(process.argv[2], "utf8"), scope);
const refuse = () => { const s = streams.at(-1); s.readyState = 2; s.onerror(); };
const said = {};
refuse();                                       // a 503: the browser gives up on it
said.notice = element("notice").textContent;
timers.shift()();                               // the page opens it again itself
refuse();
timers.shift()();
said.streams = streams.length;
streams.at(-1).onerror();                       // a dropped connection: the browser retries
said.after_drop = [streams.length, timers.length];
streams.at(-1).onmessage({data: JSON.stringify({user: 0, condition: "single", answers: 0,
                                                status: "wait"})});
said.told = element("notice").textContent;
for (let k = 0; k < 7; k++) { refuse(); timers.shift()(); }
said.waits = waits;
process.stdout.write(JSON.stringify(said));
"""


def test_the_page_opens_a_refused_event_stream_again_later_each_time(tmp_path):
    """A browser does not retry an EventSource after a 503, yet the page said "retrying"."""
    import json
    import shutil

    from repro.live import web

    node = shutil.which("node") or shutil.which("nodejs")
    if node is None:
        pytest.skip("needs node to run page.js outside a browser")
    harness = tmp_path / "harness.js"
    harness.write_text(HARNESS)
    import subprocess

    done = subprocess.run([node, str(harness), str(web.STATIC / "page.js")],
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    said = json.loads(done.stdout)
    assert said["notice"] == "The connection to the server was lost; retrying…"
    assert said["streams"] == 3  # opened again twice
    assert said["after_drop"] == [3, 0]  # the browser's own retry: nothing more to do
    assert said["told"] == ""  # a message clears the notice
    # later each time, at most 30 s apart; a message starts again from 1 s
    assert said["waits"] == [1000, 2000, 1000, 2000, 4000, 8000, 16000, 30000, 30000]


# -- a flood of connections that send nothing ---------------------------------------------------

def test_a_persons_page_gets_through_a_flood_of_connections_that_send_nothing(monkeypatch):
    """1,100 half-open connections once kept a person's page at 503 until they timed out."""
    import http.client
    import socket
    from types import SimpleNamespace

    from repro.live import web
    from repro.live.desk import Desk

    monkeypatch.setattr(web, "MOST_CONNECTIONS", 8)
    monkeypatch.setattr(web, "MAKE_ROOM_S", 0.0)  # (1 s: a connection's request has come)
    desk = Desk([0], about={})
    desk.show(0, robots=[(4, [[0.0, 0.0]]), (2, [[0.0, 0.0]])], deliver=lambda *a: None)
    sockets = web.listen(0)
    site = SimpleNamespace(port=web.port_of(sockets))
    served = web.Site(desk, sockets=sockets)
    served.start()
    flood = []
    try:
        stream = socket.create_connection(("127.0.0.1", site.port), timeout=30)
        stream.sendall(_head(site.port, "GET", "/user/0/events"))
        seen = b""
        while b"data: " not in seen:
            seen += stream.recv(65536)
        flood = [socket.create_connection(("127.0.0.1", site.port), timeout=30)
                 for _ in range(40)]
        page = http.client.HTTPConnection("127.0.0.1", site.port, timeout=30)
        page.request("GET", "/user/0/view")
        reply = page.getresponse()
        assert reply.status == 200 and json.loads(reply.read())["user"] == 0
        page.close()
        closed = b""  # the longest waiting was told 503 and closed to make room
        while chunk := flood[0].recv(65536):
            closed += chunk
        assert closed.startswith(b"HTTP/1.1 503 "), closed
        desk.end("the test is over")  # the stream, in a request all along, is still served
        told = b""
        while b'"ended"' not in told:
            told += stream.recv(65536)
        stream.close()
    finally:
        for connection in flood:
            connection.close()
        served.close()
