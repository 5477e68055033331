"""The people's pages: a small tornado app on 127.0.0.1 in front of a :class:`Desk`.

Routes, ``<u>`` being a user answered by a person:

- ``GET /``: a link to each person's page;
- ``GET /user/<u>``: her page (``static/page.html`` and ``page.js``): her pair as an animated top
  view of the two robots' recorded paths in the arena, drawn to scale, and a button under each;
- ``GET /user/<u>/view``: what her page shows now, as JSON (:meth:`Desk.view`);
- ``GET /user/<u>/events``: the same, pushed as server-sent events at every change;
- ``POST /user/<u>/answer`` with JSON ``{"pair": <number>, "winner": <robot id>}``: 200 and
  ``{"answers": <her count>}`` once it entered the server's queue; else ``{"error": "<why>"}``
  with 400 (malformed: not JSON, not those two whole numbers, a robot not in the pair), 409
  (stale: a pair not asked, a second answer, the run over) or 404 (no such person). A refused
  answer changes nothing.

Only JSON bodies are taken, so a page of another site cannot post an answer without a CORS
preflight, which this app never grants. Only requests addressed to this server are answered:
one whose ``Host`` is not 127.0.0.1, localhost or [::1] at its port is refused with 421, so a
page of another site whose name a DNS rebinding points at 127.0.0.1 can neither read a view nor
post an answer. What cannot be read is refused with 400, never a 500: a body nested too deeply
for the JSON parser, a user number of more than :data:`USER_DIGITS` digits.

A request body is bounded: an answer of more than :data:`ANSWER_BYTES` is refused with 413 and
never held (one declared past :data:`READ_BYTES` at once, unread, its connection closed; a
smaller one read to its end, past the limit unkept, so that the page can read the refusal), and
a body sent to any other route is not read past :data:`READ_BYTES` (400, closed).

What the server holds is bounded (:class:`_Bounded`): at most :func:`most_connections` at once
(fewer under a low ``ulimit -n``, so that the run keeps the files it needs to save). Past it, a
new connection takes the place of the one that has waited longest for a request, if that is
:data:`MAKE_ROOM_S` or more (answered 503 and closed): a flood of connections that send
nothing, or their headers slowly, cannot keep a person's page out for longer. One that finds
no such connection is answered 503 and closed. At most :data:`STREAMS_PER_USER` event streams
per person (503 past it); a connection idle for :data:`IDLE_S` closed. A burst of refusals,
or a system out of file descriptors, is one line on stderr, not one per connection.
"""

from __future__ import annotations

import asyncio
import contextlib
import errno
import json
import resource
import socket
import sys
import threading
import time
from pathlib import Path

import tornado.httpserver
import tornado.httputil
import tornado.iostream
import tornado.netutil
import tornado.web

from repro.live.desk import Desk, Malformed, Stale

ADDRESS = "127.0.0.1"
STATIC = Path(__file__).parent / "static"
PING_S = 15.0  # a comment line on an idle event stream, so a closed page is noticed
LINGER_S = 0.5  # after the run, time for every open page to be told it ended
USER_DIGITS = 9  # the longest user number read; a longer one is refused, not converted
ANSWER_BYTES = 1024  # an answer's body, at most (one is about 30 bytes)
READ_BYTES = 65536  # a body declared longer is not read at all (its connection is closed)
LOOPBACK = ("127.0.0.1", "localhost", "[::1]")  # the names a page of this server is at
MOST_CONNECTIONS = 256  # connections held at once, at most (fewer under a low ulimit -n)
RESERVED_FILES = 48  # file descriptors left to the run (its Parquet files, its workers' pipes)
STREAMS_PER_USER = 8  # event streams one person may hold open (a page each)
IDLE_S = 60.0  # a connection with no request for this long is closed
MAKE_ROOM_S = 1.0  # one with no request for this long is closed to make room for a new one
PAUSE_S = 0.5  # out of file descriptors: accept nothing for this long
SAID_EVERY_S = 10.0  # refusals are told at most once in this long
OUT_OF_FILES = (errno.EMFILE, errno.ENFILE, errno.ENOBUFS, errno.ENOMEM)
BUSY = (b"HTTP/1.1 503 Service Unavailable\r\nContent-Type: application/json\r\n"
        b"Connection: close\r\nContent-Length: 57\r\n\r\n"
        b'{"error": "this server holds no more connections: retry"}')


def most_connections() -> int:
    """The connections the server holds at once: what the file limit leaves the run."""
    soft = resource.getrlimit(resource.RLIMIT_NOFILE)[0]
    if soft == resource.RLIM_INFINITY:
        return MOST_CONNECTIONS
    return max(4, min(MOST_CONNECTIONS, soft - RESERVED_FILES))


def listen(port: int) -> list[socket.socket]:
    """Bind ``port`` on 127.0.0.1 only (0: any free port); raises OSError if it is taken."""
    return tornado.netutil.bind_sockets(port, address=ADDRESS)


def port_of(sockets: list[socket.socket]) -> int:
    """The port the sockets of :func:`listen` are bound to."""
    return sockets[0].getsockname()[1]


def hosts(port: int) -> frozenset[str]:
    """The ``Host`` headers of a request to this server at ``port`` (lower case)."""
    names = {f"{name}:{port}" for name in LOOPBACK}
    return frozenset(names | set(LOOPBACK) if port == 80 else names)  # :80 may go unsaid


class _Changes:
    """Wakes every waiting event stream when the desk changes (called from any thread)."""

    def __init__(self, loop: asyncio.AbstractEventLoop) -> None:
        self.loop = loop
        self.event = asyncio.Event()
        self.closing = False  # the server is closing: every stream ends when woken
        self.streams: set[asyncio.Task] = set()  # the event streams being served
        self.per_user: dict[int, int] = {}  # of them, each person's

    def __call__(self) -> None:
        with contextlib.suppress(RuntimeError):  # the loop is closed: no page is left to tell
            self.loop.call_soon_threadsafe(self._pulse)

    def _pulse(self) -> None:
        self.event.set()
        self.event.clear()


class _Local(tornado.web.RequestHandler):
    """A handler answering only requests addressed to this server (421 else)."""

    def prepare(self) -> None:
        if self.request.host.lower() not in self.settings["hosts"]:
            return self.refuse(421, "this server answers requests to 127.0.0.1, localhost "
                                    "or [::1] at its port only")
        self.admit()

    def admit(self) -> None:
        """Check the request further, its host being right (refuse it to end it)."""

    def refuse(self, status: int, message: str) -> None:
        """End the request with ``status`` and ``{"error": message}``."""
        self.set_status(status)
        self.finish({"error": message})


class _Person(_Local):
    """A handler of ``/user/<u>...``: 404 unless ``u`` is answered by a person."""

    def initialize(self, desk: Desk, changes: _Changes) -> None:
        self.desk, self.changes = desk, changes

    def admit(self) -> None:
        digits = self.path_args[0]
        if len(digits) > USER_DIGITS:
            return self.refuse(400, f"a user number has at most {USER_DIGITS} digits")
        self.user = int(digits)
        if self.user not in self.desk.users:
            self.refuse(404, f"user {self.user} is not answered by a person in this run")

    def set_default_headers(self) -> None:
        self.set_header("Cache-Control", "no-store")


class _Page(_Person):
    def get(self, user: str) -> None:
        self.set_header("Content-Type", "text/html; charset=utf-8")
        self.finish((STATIC / "page.html").read_bytes())


class _View(_Person):
    def get(self, user: str) -> None:
        self.finish(self.desk.view(self.user))


class _Events(_Person):
    async def get(self, user: str) -> None:
        held = self.changes.per_user.get(self.user, 0)
        if held >= STREAMS_PER_USER:
            return self.refuse(503, f"user {self.user} has {held} pages open already, the most "
                                    f"this server serves: close one")
        self.set_header("Content-Type", "text/event-stream")
        self.gone = asyncio.Event()  # the page closed its end: the stream ends at once
        stream = asyncio.current_task()
        self.changes.streams.add(stream)
        self.changes.per_user[self.user] = held + 1
        try:
            await self._stream()
        finally:
            self.changes.streams.discard(stream)
            self.changes.per_user[self.user] -= 1

    def on_connection_close(self) -> None:  # noqa: D102 (tornado's)
        if hasattr(self, "gone"):
            self.gone.set()

    async def _stream(self) -> None:
        sent = None
        while not self.changes.closing and not self.gone.is_set():
            view = self.desk.view(self.user)
            if view["version"] != sent:
                sent = view["version"]
                self.write(f"data: {json.dumps(view)}\n\n")
            elif not await self._changed():
                self.write(": ping\n\n")
            else:
                continue
            try:
                await self.flush()
            except tornado.iostream.StreamClosedError:
                return
            if view["status"] == "ended":
                return

    async def _changed(self) -> bool:
        """Wait for a change (True), the page to go (True: the loop then ends) or a ping's time."""
        waits = {asyncio.ensure_future(self.changes.event.wait()),
                 asyncio.ensure_future(self.gone.wait())}
        done, pending = await asyncio.wait(waits, timeout=PING_S,
                                           return_when=asyncio.FIRST_COMPLETED)
        for wait in pending:
            wait.cancel()
        return bool(done)


def _declared(length: str) -> int:
    """The body length a ``Content-Length`` declares; 0 if malformed (tornado refuses it)."""
    length = length.strip()
    if not length.isdigit():
        return 0
    return int(length) if len(length) < 19 else READ_BYTES + 1  # 19 digits: past any body


@tornado.web.stream_request_body
class _Answer(_Person):
    """An answer: its body read as it comes, never more than :data:`ANSWER_BYTES` kept."""

    TOO_LARGE = f"an answer's body is at most {ANSWER_BYTES} bytes"

    def admit(self) -> None:
        super().admit()
        if self._finished:
            return
        self.body, self.over = bytearray(), False
        declared = _declared(self.request.headers.get("Content-Length", ""))
        if declared > READ_BYTES:  # refused unread; the connection closes after the reply
            self.request.connection.set_max_body_size(declared)  # (no second reply of 400)
            return self.refuse(413, self.TOO_LARGE)
        self.request.connection.set_max_body_size(READ_BYTES)  # a chunked body too

    def data_received(self, chunk: bytes) -> None:  # noqa: D102 (tornado's)
        if self.over or len(self.body) + len(chunk) > ANSWER_BYTES:
            self.over = True  # read on to its end (at most READ_BYTES), not kept
            self.body.clear()
        else:
            self.body += chunk

    async def post(self, user: str) -> None:
        if self.over:
            return self.refuse(413, self.TOO_LARGE)
        kind = self.request.headers.get("Content-Type", "").split(";")[0].strip().lower()
        if kind != "application/json":
            return self.refuse(400, "send the answer as JSON (Content-Type: application/json)")
        try:
            body = json.loads(self.body)
        except (ValueError, RecursionError):  # RecursionError: nested too deeply to read
            return self.refuse(400, "the answer is not valid JSON, or is nested too deeply")
        if not isinstance(body, dict) or sorted(body) != ["pair", "winner"]:
            return self.refuse(400, "an answer is {\"pair\": <pair number>, "
                                    "\"winner\": <robot id>}, nothing else")
        try:
            count = await asyncio.wrap_future(
                self.desk.answer(self.user, pair=body["pair"], winner=body["winner"]))
        except Malformed as err:
            return self.refuse(400, str(err))
        except Stale as err:
            return self.refuse(409, str(err))
        self.finish({"answers": count})


class _Index(_Local):
    def initialize(self, desk: Desk) -> None:
        self.desk = desk

    def get(self) -> None:
        links = "".join(f'<li><a href="/user/{u}">user {u}</a></li>' for u in self.desk.users)
        self.finish("<!doctype html><title>repro serve</title><h1>repro serve</h1>"
                    + (f"<ul>{links}</ul>" if links else "<p>No user is a person in this run."))


class _Static(_Local, tornado.web.StaticFileHandler):
    """The page's script."""


def app(desk: Desk, changes: _Changes, *, port: int) -> tornado.web.Application:
    """The application in front of ``desk``, served at ``port``."""
    person = {"desk": desk, "changes": changes}
    return tornado.web.Application([
        (r"/", _Index, {"desk": desk}),
        (r"/user/([0-9]+)/?", _Page, person),
        (r"/user/([0-9]+)/view", _View, person),
        (r"/user/([0-9]+)/events", _Events, person),
        (r"/user/([0-9]+)/answer", _Answer, person),
        (r"/static/(page\.js)", _Static, {"path": str(STATIC)}),
    ], log_function=_quiet, hosts=hosts(port))


def _quiet(handler: tornado.web.RequestHandler) -> None:
    """No access log: refusals are the page's to show; errors still go to tornado's log."""


def _turn_away(connection: socket.socket) -> None:
    """Answer :data:`BUSY` on ``connection`` and end its sending (the caller closes it)."""
    with contextlib.suppress(OSError):
        connection.setblocking(False)
        connection.recv(65536)  # what of its request is here: no reset on close
    with contextlib.suppress(OSError):
        connection.send(BUSY)
        connection.shutdown(socket.SHUT_WR)


class _Watched(tornado.httputil.HTTPMessageDelegate):
    """A request's delegate that tells its server when the request's headers came in."""

    def __init__(self, inner: tornado.httputil.HTTPMessageDelegate, came: object) -> None:
        self.inner, self.came = inner, came

    def headers_received(self, start_line, headers):  # noqa: D102 (tornado's)
        self.came()
        return self.inner.headers_received(start_line, headers)

    def data_received(self, chunk):  # noqa: D102 (tornado's)
        return self.inner.data_received(chunk)

    def finish(self) -> None:  # noqa: D102 (tornado's)
        self.inner.finish()

    def on_connection_close(self) -> None:  # noqa: D102 (tornado's)
        self.inner.on_connection_close()


class _Bounded(tornado.httpserver.HTTPServer):
    """An HTTP server that holds at most ``most`` connections and survives running out of files.

    Its own accept loop (in place of tornado's, which raises on every try while the process
    is out of file descriptors): a connection past ``most`` takes the place of the connection
    that has waited longest for a request (closed), or, with every connection in a request, is
    answered :data:`BUSY` and closed; out of descriptors, it stops accepting for
    :data:`PAUSE_S`. Each is told on stderr at most once every :data:`SAID_EVERY_S`.
    """

    most = MOST_CONNECTIONS

    def add_sockets(self, sockets) -> None:  # noqa: D102 (tornado's)
        self._said = {}
        self._waiting: dict[object, float] = {}  # no request under way since, oldest first
        self._leaving: set[object] = set()  # closed to make room, not yet gone
        for sock in sockets:
            self._sockets[sock.fileno()] = sock
            self._handlers[sock.fileno()] = self._listen(sock)

    def _listen(self, sock: socket.socket):
        loop = asyncio.get_running_loop()
        loop.add_reader(sock.fileno(), self._accept, sock)
        return lambda: loop.remove_reader(sock.fileno())

    def _accept(self, sock: socket.socket) -> None:
        for _ in range(128):  # then let the loop serve the others
            try:
                connection, address = sock.accept()
            except (BlockingIOError, InterruptedError):
                return
            except ConnectionAbortedError:
                continue
            except OSError as err:
                if err.errno not in OUT_OF_FILES:
                    raise
                self._say("files", f"repro serve: out of file descriptors ({err.strerror}): "
                                   f"accepting no connection for {PAUSE_S:g} s")
                self._pause(sock)
                return
            if len(self._connections) - len(self._leaving) >= self.most and self._waiting \
                    and time.monotonic() - next(iter(self._waiting.values())) >= MAKE_ROOM_S:
                self._say("flood", f"repro serve: {self.most} connections held, the most it "
                                   f"holds: closing those that wait longest without a request")
                oldest = next(iter(self._waiting))
                del self._waiting[oldest]
                self._leaving.add(oldest)
                _turn_away(oldest.stream.socket)
                oldest.stream.close()
            if len(self._connections) - len(self._leaving) >= self.most:
                self._say("busy", f"repro serve: {self.most} connections held, the most it "
                                  f"holds, none waiting {MAKE_ROOM_S:g} s for a request: "
                                  f"answering more with 503")
                _turn_away(connection)
                connection.close()
                continue
            self._handle_connection(connection, address)

    def handle_stream(self, stream, address) -> None:  # noqa: D102 (tornado's)
        before = set(self._connections)
        super().handle_stream(stream, address)
        for server_conn in self._connections - before:  # it waits for its first request now
            self._waiting[server_conn] = time.monotonic()

    def start_request(self, server_conn, request_conn):  # noqa: D102 (tornado's)
        self._waiting.setdefault(server_conn, time.monotonic())  # waiting (again) since
        return _Watched(super().start_request(server_conn, request_conn),
                        lambda: self._waiting.pop(server_conn, None))

    def on_close(self, server_conn) -> None:  # noqa: D102 (tornado's)
        self._waiting.pop(server_conn, None)
        self._leaving.discard(server_conn)
        super().on_close(server_conn)

    def _pause(self, sock: socket.socket) -> None:
        loop = asyncio.get_running_loop()
        loop.remove_reader(sock.fileno())

        def resume() -> None:
            if sock.fileno() in self._sockets:  # not stopped meanwhile
                loop.add_reader(sock.fileno(), self._accept, sock)

        loop.call_later(PAUSE_S, resume)

    def _say(self, what: str, line: str) -> None:
        now = time.monotonic()
        if now - self._said.get(what, -SAID_EVERY_S) >= SAID_EVERY_S:
            self._said[what] = now
            print(line, file=sys.stderr, flush=True)


class Site:
    """The pages of one desk, served on ``sockets`` from a thread of their own until closed.

    Args:
        desk: the desk the pages show and answer at.
        sockets: from :func:`listen`.
    """

    def __init__(self, desk: Desk, *, sockets: list[socket.socket]) -> None:
        self.desk, self.sockets = desk, sockets
        self._ready = threading.Event()
        self._thread = threading.Thread(target=asyncio.run, args=(self._serve(),),
                                        name="repro-serve-web", daemon=True)

    def start(self) -> None:
        """Start serving; return once the pages are served."""
        self._thread.start()
        self._ready.wait()

    def close(self) -> None:
        """Give open pages a moment to show the desk's last state, then stop serving (wait)."""
        self._loop.call_soon_threadsafe(self._closing.set)
        self._thread.join()

    async def _serve(self) -> None:
        self._loop, self._closing = asyncio.get_running_loop(), asyncio.Event()
        changes = _Changes(self._loop)
        self.desk.watch(changes)
        server = _Bounded(app(self.desk, changes, port=port_of(self.sockets)),
                          idle_connection_timeout=IDLE_S, max_body_size=READ_BYTES)
        server.most = most_connections()
        server.add_sockets(self.sockets)
        self._ready.set()
        await self._closing.wait()
        await asyncio.sleep(LINGER_S)
        server.stop()
        changes.closing = True
        changes()
        if changes.streams:  # each ends when woken; a page gone already is not waited for
            await asyncio.wait(set(changes.streams))
        await server.close_all_connections()
