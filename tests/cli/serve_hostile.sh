#!/usr/bin/env bash
# `tuner serve` against slow and hostile clients (docs/service.md "Limits"):
#   1. 200 clients that trickle a request's headers (one line per second) hold no thread the
#      others need: /health, with the right token, answers within 1 s each time while they are
#      connected; each is cut off at the header deadline (--header-timeout 2: closed within 4 s).
#   2. a chunked upload (5 MiB) is answered 411 without its body being read: the server's
#      resident memory stays below 100 MiB;
#   2b. a refused request (no token) is answered once and its connection closed, its body
#      unread; "Expect: 100-continue" gets the 401 instead of the go-ahead;
#   3. a 20 kB job id is answered 4xx at once;
#   4. beyond --max-connections a client is answered 503 at once, and served again when the
#      others are gone.
set -euo pipefail
TUNER=$1
# shellcheck source=serve_lib.bash
source "$(dirname "$0")/serve_lib.bash"

start_server "$tmp/server.log" --db "$tmp/jobs.db" --workers 0 --token T0K --header-timeout 2 \
  --max-connections 230
"$PY" - "${BASE#http://}" "$SERVER_PID" <<'PY'
import os, socket, sys, threading, time

host, port = sys.argv[1].rsplit(":", 1)
port = int(port)
pid = int(sys.argv[2])


def connect():
    s = socket.create_connection((host, port), timeout=10)
    s.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
    return s


def request(raw, timeout=5.0):
    """Sends raw bytes, returns (status, seconds) of the response."""
    t0 = time.monotonic()
    s = connect()
    s.settimeout(timeout)
    try:
        s.sendall(raw)
    except OSError:
        pass  # the server may answer and close before reading everything
    data = b""
    try:
        while b"\r\n\r\n" not in data:
            chunk = s.recv(65536)
            if not chunk:
                break
            data += chunk
    finally:
        s.close()
    status = int(data.split(b" ", 2)[1]) if data.startswith(b"HTTP/1.1 ") else None
    return status, time.monotonic() - t0


def rss_mib():
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    return float("nan")


health = b"GET /health HTTP/1.1\r\nHost: x\r\nAuthorization: Bearer T0K\r\nConnection: close\r\n\r\n"
assert request(health)[0] == 200

# 1. Slow clients.
slow = []
for _ in range(200):
    s = connect()
    s.sendall(b"POST /jobs HTTP/1.1\r\nHost: x\r\n")
    slow.append(s)
stop = threading.Event()


def trickle():
    while not stop.is_set():
        for s in slow:
            try:
                s.sendall(b"X-Slow: 1\r\n")
            except OSError:
                pass
        time.sleep(1.0)


t = threading.Thread(target=trickle, daemon=True)
t.start()
time.sleep(0.5)
times = []
for _ in range(5):
    status, dt = request(health)
    assert status == 200, status
    times.append(dt)
    time.sleep(0.1)
assert max(times) < 1.0, times
t0 = time.monotonic()
closed = 0
for s in slow:
    s.settimeout(max(0.1, 4.0 - (time.monotonic() - t0)))
    try:
        while s.recv(65536):
            pass
        closed += 1  # EOF: the server cut it off
    except (socket.timeout, OSError):
        pass
stop.set()
for s in slow:
    s.close()
assert closed == len(slow), f"{closed} of {len(slow)} slow clients cut off within 4 s"
print(f"200 slow clients: /health in {max(times) * 1000:.0f} ms at most; all cut off within "
      f"{time.monotonic() - t0:.1f} s")

# 2. Chunked upload.
body = b"".join(b"100000\r\n" + b"x" * 0x100000 + b"\r\n" for _ in range(5)) + b"0\r\n\r\n"
status, dt = request(b"POST /jobs HTTP/1.1\r\nHost: x\r\nAuthorization: Bearer T0K\r\n"
                     b"Content-Type: application/json\r\nTransfer-Encoding: chunked\r\n\r\n" + body)
assert status == 411, status
assert rss_mib() < 100, rss_mib()
print(f"chunked 5 MiB upload: 411 in {dt * 1000:.0f} ms; server RSS {rss_mib():.0f} MiB")

# 2b. A refused request's body is not read and is not taken for a next request: 401, then the
# connection closes (no stray 400); with "Expect: 100-continue" the 401 comes instead of the
# go-ahead.
for expect in (b"", b"Expect: 100-continue\r\n"):
    s = connect()
    s.settimeout(5)
    s.sendall(b"POST /jobs HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n" + expect +
              b"Content-Length: 13\r\n\r\n" + (b"" if expect else b'{"name": "x"}'))
    data = b""
    while True:
        chunk = s.recv(65536)
        if not chunk:
            break
        data += chunk
    s.close()
    assert data.startswith(b"HTTP/1.1 401 "), data[:80]
    assert data.count(b"HTTP/1.1 ") == 1 and b"100 Continue" not in data, data
print("unauthorised POST: one 401, body unread, connection closed (with and without Expect)")

# 3. Huge id.
status, dt = request(b"GET /jobs/" + b"a" * 20000 + b" HTTP/1.1\r\nHost: x\r\n"
                     b"Authorization: Bearer T0K\r\nConnection: close\r\n\r\n")
assert status is not None and 400 <= status < 500 and dt < 1.0, (status, dt)
print(f"20 kB id: {status} in {dt * 1000:.0f} ms")

# 4. Connection limit: 230 open connections (idle after a first request line), then one more.
held = []
for _ in range(230):
    s = connect()
    s.sendall(b"GET /health HTTP/1.1\r\n")
    held.append(s)
time.sleep(0.3)
status, dt = request(health)
assert status == 503 and dt < 1.0, (status, dt)
for s in held:
    s.close()
time.sleep(0.3)
assert request(health)[0] == 200
print(f"connection 231 of 230: 503 in {dt * 1000:.0f} ms; served again once they left")
PY
stop_server
SERVER_PID=""
echo "1 passed, 0 failed"
