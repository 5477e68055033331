"""The live server under load: 200 connections at once to `repro serve` under `ulimit -n 64`
(issue 34, item 1). Before its bound, the accept loop printed a traceback per try (hundreds of
thousands of lines) and the run could lose a file it needed to save."""

import json
import resource
import socket
import subprocess
import sys
import threading
import time

import pytest
from testdata import QUICK

FILES = 64  # the session's file limit
CONNECTIONS = 200


def _lowered() -> None:
    resource.setrlimit(resource.RLIMIT_NOFILE, (FILES, FILES))


def _status(sock: socket.socket) -> int:
    """The status of the response on ``sock`` (its first line), 0 if none came in time."""
    sock.settimeout(20)
    data = b""
    try:
        while b"\r\n" not in data:
            chunk = sock.recv(256)
            if not chunk:
                break
            data += chunk
    except OSError:
        return 0
    parts = data.split(b" ", 2)
    return int(parts[1]) if len(parts) > 1 and parts[1].isdigit() else 0


def _request(port: int, method: str, path: str, body: dict | None = None) -> tuple[int, dict]:
    sock = socket.create_connection(("127.0.0.1", port), timeout=20)
    data = json.dumps(body).encode() if body is not None else b""
    sock.sendall(f"{method} {path} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nConnection: close\r\n"
                 f"Content-Type: application/json\r\nContent-Length: {len(data)}\r\n\r\n"
                 .encode() + data)
    reply = b""
    while chunk := sock.recv(65536):
        reply += chunk
    sock.close()
    head, _, text = reply.partition(b"\r\n\r\n")
    return int(head.split(b" ")[1]), json.loads(text) if text else {}


@pytest.mark.slow
def test_a_session_under_200_connections_and_a_low_file_limit_is_saved_and_replays(tmp_path):
    root = tmp_path / "live"
    serve = subprocess.Popen(
        [sys.executable, "-m", "repro", "serve", "--profile", str(QUICK), "--condition",
         "single", "--port", "0", "--speed", "1e6", "--duration", "30", "--jobs", "1",
         "--root", str(root)], stderr=subprocess.PIPE, text=True, preexec_fn=_lowered)
    lines, port = [], []
    found = threading.Event()

    def read() -> None:
        for line in serve.stderr:
            lines.append(line)
            if line.startswith("user 0: http://127.0.0.1:"):
                port.append(int(line.rsplit(":", 1)[1].split("/")[0]))
                found.set()

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    try:
        assert found.wait(120), "".join(lines)
        held = []
        for _ in range(CONNECTIONS):  # every page's event stream, at once, all held open
            sock = socket.create_connection(("127.0.0.1", port[0]), timeout=20)
            sock.sendall(f"GET /user/0/events HTTP/1.1\r\nHost: 127.0.0.1:{port[0]}\r\n\r\n"
                         .encode())
            held.append(sock)
        statuses = [_status(sock) for sock in held]
        for sock in held:
            sock.close()
        assert set(statuses) == {200, 503} and statuses.count(200) <= 8  # a person's most
        deadline = time.monotonic() + 60
        while (view := _request(port[0], "GET", "/user/0/view"))[0] == 503 \
                or view[1]["status"] != "choose":  # 503 until the server has seen them go
            assert time.monotonic() < deadline and view[1].get("status") != "ended"
            time.sleep(0.05)
        view = view[1]
        pair = view["pair"]
        assert _request(port[0], "POST", "/user/0/answer",
                        {"pair": pair["number"], "winner": pair["robots"][0]["id"]}) == (
            200, {"answers": 1})
        assert serve.wait(timeout=180) == 0
    finally:
        serve.kill()
        reader.join(timeout=10)
    assert len(lines) < 20, "".join(lines[:40])  # bounded: a line per burst, not per try
    assert any("connections held, the most it holds" in line for line in lines)
    run = next(root.glob("quick/cadence=10/single/seed=0000"))
    replayed = subprocess.run([sys.executable, "-m", "repro", "replay", str(run)],
                              capture_output=True, text=True)
    assert replayed.stdout.strip() == "identical", replayed.stderr
