"""The connection model of hetuav-server, against the real binary on loopback: header and body
deadlines, the connection limit (eviction of stalled connections, the health reserve, fast
refusal), the admin port, and a storm of slow and excess connections (release build only)."""
import json
import os
import re
import resource
import socket
import subprocess
import sys
import threading
import time
import unittest

from harness import Server, SCENARIOS_DIR
from test_service import NGINX, plan_request, start_nginx

SCRIPTS = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "scripts", "py")
sys.path.insert(0, SCRIPTS)
import slow_clients  # noqa: E402  (scripts/py/slow_clients.py: the load the tests and loadtest share)

HALF = b"POST /v1/plan HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\nX-Slow: "


def raise_open_file_limit():
    soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
    if soft < hard:
        resource.setrlimit(resource.RLIMIT_NOFILE, (hard, hard))
    return resource.getrlimit(resource.RLIMIT_NOFILE)[0]


def metric(srv, name, port="data"):
    text = srv.get("/metrics").body.decode()
    hit = re.search(r"^" + re.escape(name) + r'\{port="' + port + r'"\} (\d+)', text, re.M)
    return int(hit.group(1)) if hit else None


def wait_for_no_connections(srv, timeout=5):
    """Until the server has no connection open but the one asking (the harness's readiness
    probe and earlier requests have ended)."""
    end = time.time() + timeout
    while metric(srv, "hetuav_connections_open") != 1:
        if time.time() > end:
            raise AssertionError("connections still open")
        time.sleep(0.02)


def open_busy(srv, n):
    """n connections being served: headers complete, body pending (never evicted)."""
    busy = [socket.create_connection(("127.0.0.1", srv.port)) for _ in range(n)]
    for c in busy:
        c.sendall(b"POST /v1/plan HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
                  b"Content-Length: 100\r\n\r\n{")
    time.sleep(0.3)
    return busy


def read_until_closed(sock, timeout):
    """Everything the server sends until it closes (b"" if it only closes); raises on timeout."""
    sock.settimeout(timeout)
    data = b""
    while True:
        chunk = sock.recv(65536)
        if not chunk:
            return data
        data += chunk


def read_response(sock, timeout=5):
    """One whole response (headers and Content-Length body) from a keep-alive connection."""
    sock.settimeout(timeout)
    data = b""
    while True:
        head, sep, rest = data.partition(b"\r\n\r\n")
        if sep:
            m = re.search(rb"(?i)content-length:\s*(\d+)", head)
            if len(rest) >= (int(m.group(1)) if m else 0):
                return data
        chunk = sock.recv(65536)
        if not chunk:
            return data
        data += chunk


def rss_kib(pid):
    with open(f"/proc/{pid}/status", encoding="ascii") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    return 0


class SlowClientTest(unittest.TestCase):
    """Clients that stall or dribble their headers or bodies are closed at the deadlines and
    cost no thread while they wait; nobody else waits for them."""

    def test_stalled_and_dribbling_headers_are_closed_at_the_header_deadline(self):
        srv = Server("--header-timeout-s", "2", "--no-access-log")
        socks = []
        try:
            stop = threading.Event()
            socks = [socket.create_connection(("127.0.0.1", srv.port)) for _ in range(60)]
            for c in socks:
                c.sendall(HALF)
            opened = time.monotonic()

            def dribble():  # the last 20 send a byte every 0.2 s: each read is prompt
                while not stop.wait(0.2):
                    for c in socks[40:]:
                        try:
                            c.send(b"a")
                        except OSError:
                            pass

            feeder = threading.Thread(target=dribble)
            feeder.start()
            try:
                time.sleep(0.3)
                # Waiting for headers holds no thread: 60 connections, a handful of threads.
                self.assertLess(metric(srv, "hetuav_connection_threads"), 20)
                for _ in range(5):
                    t = time.monotonic()
                    self.assertEqual(srv.get("/livez").status, 200)
                    self.assertLess(time.monotonic() - t, 0.5)
                    self.assertEqual(srv.post("/v1/plan", plan_request()).status, 200)
                answers = []
                for c in socks:
                    answers.append((read_until_closed(c, 6), time.monotonic() - opened))
            finally:
                stop.set()
                feeder.join()
            for data, after in answers:
                self.assertTrue(data.startswith(b"HTTP/1.1 408 "), data[:60])
                self.assertIn(b'"code":"request_timeout"', data)
                self.assertLess(after, 2.0 + 1.5)
            self.assertGreaterEqual(min(after for _, after in answers), 1.9)
            self.assertGreaterEqual(metric(srv, "hetuav_connection_header_timeouts_total"), 60)
        finally:
            for c in socks:
                c.close()
            self.assertEqual(srv.stop(), 0)

    def test_a_slow_body_is_closed_at_its_deadline(self):
        # Deadline: 1 s + 20000 bytes at 20000 bytes/s = 2 s after the headers.
        srv = Server("--body-timeout-s", "1", "--min-body-rate", "20000", "--no-access-log")
        c = socket.create_connection(("127.0.0.1", srv.port))
        try:
            c.sendall(b"POST /v1/plan HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
                      b"Content-Length: 20000\r\n\r\n{")
            t = time.monotonic()
            stop = threading.Event()

            def dribble():
                while not stop.wait(0.1):
                    try:
                        c.send(b" ")
                    except OSError:
                        return

            feeder = threading.Thread(target=dribble)
            feeder.start()
            try:
                read_until_closed(c, 8)
            except ConnectionResetError:
                pass
            finally:
                stop.set()
                feeder.join()
            after = time.monotonic() - t
            self.assertGreater(after, 1.8)
            self.assertLess(after, 3.5)
            self.assertEqual(metric(srv, "hetuav_connection_body_timeouts_total"), 1)
            self.assertEqual(srv.post("/v1/plan", plan_request()).status, 200)
        finally:
            c.close()
            self.assertEqual(srv.stop(), 0)

    def test_a_keepalive_connections_next_request_has_a_header_deadline(self):
        srv = Server("--header-timeout-s", "1", "--keepalive-timeout-s", "30", "--no-access-log")
        c = socket.create_connection(("127.0.0.1", srv.port))
        try:
            c.sendall(b"GET /livez HTTP/1.1\r\nHost: x\r\n\r\n")
            self.assertTrue(read_response(c).startswith(b"HTTP/1.1 200"))
            time.sleep(1.5)  # idle longer than the header deadline: keep-alive allows it
            c.sendall(b"GET /livez HTTP/1.1\r\nHost: x\r\n\r\n")
            self.assertTrue(read_response(c).startswith(b"HTTP/1.1 200"))
            c.sendall(b"GET /livez HTTP/1.1\r\n")  # then half a request, dribbled
            t = time.monotonic()
            try:
                for _ in range(40):
                    time.sleep(0.1)
                    c.send(b"X")
            except OSError:
                pass
            after = time.monotonic() - t
            self.assertLess(after, 1.0 + 1.0)
            self.assertGreaterEqual(metric(srv, "hetuav_connection_header_timeouts_total"), 1)
        finally:
            c.close()
            self.assertEqual(srv.stop(), 0)

    def test_a_flood_of_one_byte_segments_delays_nobody(self):
        # Every segment is an arrival; a waiting connection's peek re-reads its whole queue,
        # so a dribbler is handed to a thread after a few: health stays prompt.
        srv = Server("--no-access-log")
        stop = threading.Event()
        socks = []
        try:
            for _ in range(20):
                c = socket.create_connection(("127.0.0.1", srv.port))
                c.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
                c.sendall(HALF)
                socks.append(c)

            def flood(c):
                try:
                    while not stop.is_set():
                        c.send(b"a")
                except OSError:
                    pass

            floods = [threading.Thread(target=flood, args=(c,)) for c in socks]
            for f in floods:
                f.start()
            try:
                worst = 0.0
                for _ in range(15):
                    t = time.monotonic()
                    self.assertEqual(srv.get("/livez", timeout=10).status, 200)
                    worst = max(worst, time.monotonic() - t)
                    time.sleep(0.1)
            finally:
                stop.set()
                for f in floods:
                    f.join()
            self.assertLess(worst, 0.5)
        finally:
            for c in socks:
                c.close()
            self.assertEqual(srv.stop(), 0)

    def test_headers_over_the_budget_end_the_connection(self):
        # httplib buffers a header line without bound: the pool cuts it at 64 KiB.
        srv = Server("--no-access-log")
        c = socket.create_connection(("127.0.0.1", srv.port))
        try:
            rss_before = rss_kib(srv.proc.pid)
            c.sendall(b"GET /livez HTTP/1.1\r\nHost: x\r\nX-Pad: ")
            sent = 0
            with self.assertRaises(OSError):
                for _ in range(2000):  # 128 MiB at most
                    c.sendall(b"a" * 65536)
                    sent += 65536
            self.assertLess(sent, 32 << 20)
            self.assertLess(rss_kib(srv.proc.pid) - rss_before, 64 * 1024)
            self.assertEqual(metric(srv, "hetuav_connection_headers_too_large_total"), 1)
            self.assertEqual(srv.get("/livez").status, 200)
        finally:
            c.close()
            self.assertEqual(srv.stop(), 0)

    def test_a_get_with_a_body_is_refused_not_parsed_as_a_second_request(self):
        srv = Server("--no-access-log")
        try:
            smuggled = b"GET /v1/policies HTTP/1.1\r\nHost: x\r\n\r\n"
            with socket.create_connection(("127.0.0.1", srv.port)) as c:
                c.sendall(b"GET /livez HTTP/1.1\r\nHost: x\r\nContent-Length: %d\r\n\r\n"
                          % len(smuggled) + smuggled)
                data = read_until_closed(c, 5)
            self.assertTrue(data.startswith(b"HTTP/1.1 400 "), data[:80])
            self.assertIn(b'"code":"bad_request"', data)
            self.assertEqual(data.count(b"HTTP/1.1 "), 1)
        finally:
            self.assertEqual(srv.stop(), 0)

    def test_the_limit_evicts_stalled_connections_then_serves_health_from_the_reserve(self):
        srv = Server("--max-connections", "4", "--health-reserve", "2", "--solver-workers", "1",
                     "--solver-queue", "0",
                     "--http-threads", "2", "--keepalive-timeout-s", "30", "--no-access-log")
        socks = []
        try:
            wait_for_no_connections(srv)
            time.sleep(0.1)
            # Four stalled connections fill the limit; after 50 ms each is evictable: a
            # newcomer that sends its request at once takes the oldest one's place.
            socks = [socket.create_connection(("127.0.0.1", srv.port)) for _ in range(4)]
            for c in socks:
                c.sendall(HALF)
            time.sleep(0.2)
            self.assertEqual(srv.post("/v1/plan", plan_request()).status, 200)
            self.assertTrue(read_until_closed(socks[0], 3).startswith(b"HTTP/1.1 503 "))
            # Four connections in the middle of a request fill the limit: none may be evicted.
            for c in socks:
                c.close()
            time.sleep(0.2)
            busy = open_busy(srv, 4)
            # At the limit: health is answered from the reserve, on a connection then closed
            # (whatever the route).
            r = srv.get("/livez")
            self.assertEqual(r.status, 200)
            self.assertEqual(r.headers.get("connection"), "close")
            for path in (b"/livez", b"/nope"):
                with socket.create_connection(("127.0.0.1", srv.port)) as c:
                    c.sendall(b"GET " + path + b" HTTP/1.1\r\nHost: x\r\n\r\n")
                    data = read_until_closed(c, 3)  # raises unless the server closes it
                    self.assertEqual(data.count(b"HTTP/1.1 "), 1)
                    self.assertEqual(data.count(b"Connection: close"), 1, data[:300])
            r = srv.post("/v1/plan", plan_request())
            self.assertEqual(r.status, 503)
            self.assertEqual(r.json()["code"], "too_many_connections")
            for c in busy:
                c.close()
            time.sleep(0.3)
            self.assertGreaterEqual(metric(srv, "hetuav_connections_evicted_total"), 1)
            self.assertEqual(srv.post("/v1/plan", plan_request()).status, 200)
        finally:
            for c in socks:
                c.close()
            self.assertEqual(srv.stop(), 0)

    def test_beyond_the_limit_and_the_reserve_a_connection_is_refused_at_once(self):
        srv = Server("--max-connections", "3", "--health-reserve", "0", "--solver-workers", "1",
                     "--solver-queue", "0",
                     "--http-threads", "1", "--no-access-log")
        busy = []
        try:
            wait_for_no_connections(srv)
            time.sleep(0.1)  # the metrics connection ends too
            busy = open_busy(srv, 3)
            for _ in range(5):
                t = time.monotonic()
                r = srv.raw(b"GET /v1/policies HTTP/1.1\r\nHost: x\r\n\r\n", method="GET",
                            path="/v1/policies")
                self.assertLess(time.monotonic() - t, 0.5)
                self.assertEqual(r.status, 503)
                self.assertEqual(r.json()["code"], "too_many_connections")
                self.assertEqual(r.headers.get("retry-after"), "1")
            for c in busy:
                c.close()
            time.sleep(0.3)
            self.assertEqual(metric(srv, "hetuav_connections_refused_total"), 5)
            self.assertEqual(srv.post("/v1/plan", plan_request()).status, 200)
        finally:
            for c in busy:
                c.close()
            self.assertEqual(srv.stop(), 0)

    def test_nginx_front_absorbs_dribblers(self):
        if not os.path.exists(NGINX):
            self.skipTest("nginx is not installed (scripts/setup installs nginx-light)")
        srv = Server("--solver-queue", "1", "--no-access-log")
        port, proc, prefix = start_nginx(srv)
        socks = []
        try:
            front = srv.through(port, proc, "nginx")
            socks = [socket.create_connection(("127.0.0.1", port)) for _ in range(100)]
            for c in socks:
                c.sendall(HALF)
            for _ in range(10):
                t = time.monotonic()
                self.assertEqual(front.get("/livez").status, 200)
                self.assertLess(time.monotonic() - t, 0.25)
                self.assertEqual(front.post("/v1/plan", plan_request()).status, 200)
        finally:
            for c in socks:
                c.close()
            proc.terminate()
            proc.wait(timeout=10)
            srv.stop()


class AdminPortTest(unittest.TestCase):
    """--admin-port: health and metrics on a pool of their own; nothing else."""

    def test_probes_and_scrapes_on_the_admin_port(self):
        from harness import free_port
        admin = free_port()
        srv = Server("--admin-port", str(admin), "--no-access-log")
        try:
            probe = Server.__new__(Server)
            probe.port, probe.final_newline = admin, True
            self.assertEqual(probe.get("/livez").status, 200)
            self.assertEqual(probe.get("/readyz").json()["status"], "ready")
            m = probe.get("/metrics").body.decode()
            self.assertIn('hetuav_connections_open{port="admin"}', m)
            r = probe.raw(b"GET /v1/policies HTTP/1.1\r\nHost: x\r\n\r\n", method="GET",
                          path="/v1/policies", check=False)
            self.assertEqual(r.status, 404)
            r = probe.raw(b"POST /v1/plan HTTP/1.1\r\nHost: x\r\nContent-Length: 2\r\n\r\n{}",
                          path="/v1/plan", check=False)
            self.assertEqual(r.status, 404)
            exe = os.environ.get("HETUAV_SERVER_BIN", "build/bin/hetuav-server")
            p = subprocess.run([exe, "--probe", "/readyz", "--port", str(srv.port),
                                "--admin-port", str(admin)], timeout=10)
            self.assertEqual(p.returncode, 0)
            # The data port's limit full of stalled clients does not reach the admin port.
            socks = [socket.create_connection(("127.0.0.1", srv.port)) for _ in range(50)]
            for c in socks:
                c.sendall(HALF)
            for _ in range(10):
                t = time.monotonic()
                self.assertEqual(probe.get("/livez").status, 200)
                self.assertLess(time.monotonic() - t, 0.25)
            for c in socks:
                c.close()
            # SIGTERM: readiness fails on the admin port while the data port drains.
            srv.signal(15)
            deadline = time.time() + 5
            while time.time() < deadline:
                try:
                    if probe.get("/readyz", check=False).status == 503:
                        break
                except OSError:
                    break
                time.sleep(0.01)
        finally:
            self.assertEqual(srv.stop(), 0)


class ConnectionStormTest(unittest.TestCase):
    """500 stalled + 50 dribbling connections held 15 s with health probes and plans beside
    them, then 4000 connections at once; the server by its defaults (release build only)."""

    def test_slow_clients_then_a_connection_storm(self):
        limit = raise_open_file_limit()
        if limit < 9000:
            self.skipTest(f"the open-file limit ({limit}) cannot hold 4000 connections")
        srv = Server("--no-access-log")
        url = f"http://127.0.0.1:{srv.port}"
        plan_file = os.path.join(srv.dir, "plan.json")
        with open(plan_file, "w", encoding="utf-8") as f:
            json.dump(plan_request(), f)
        try:
            rss_before = rss_kib(srv.proc.pid)
            out = subprocess.run([sys.executable, os.path.join(SCRIPTS, "slow_clients.py"), url,
                                  "--stalled", "500", "--dribbling", "50", "--hold", "15",
                                  "--plan", plan_file], capture_output=True, timeout=120, check=True)
            r = json.loads(out.stdout)
            self.assertEqual(r["opened"], 550, r)
            self.assertEqual(r["probe_statuses"], [200], r)
            self.assertLess(r["probe_worst_ms"], 1000.0, r)
            self.assertEqual(list(r["plans"]), ["200"], r)
            self.assertEqual(r["closed_by_server"], 550, r)  # every one, by the header deadline
            self.assertGreater(r["closed_after_s"]["min"], 4.5, r)
            self.assertLess(r["closed_after_s"]["max"], 5.0 + 1.5, r)
            self.assertGreaterEqual(metric(srv, "hetuav_connection_header_timeouts_total"), 550)

            storm = slow_clients.SlowConnections("127.0.0.1", srv.port, 4000, 0, 1.0)
            opened = time.monotonic()
            time.sleep(1.0)
            rss_peak = rss_kib(srv.proc.pid)
            refused = storm.refused
            storm.close()
            # 1024 served (and evicted in turn) + 16 on the reserve; the rest refused at once.
            self.assertGreater(refused, 4000 - 1024 - 16 - 100, refused)
            self.assertLess(time.monotonic() - opened, 5.0)
            self.assertLess(rss_peak - rss_before, 200 * 1024, (rss_before, rss_peak))
            self.assertIsNone(srv.proc.poll())
            time.sleep(1.5)
            self.assertEqual(srv.get("/livez").status, 200)
            self.assertEqual(srv.post("/v1/plan", plan_request()).status, 200)
            self.assertEqual(srv.get("/v1/policies").status, 200)
            print(f"\nRSS {rss_before // 1024} MiB before, {rss_peak // 1024} MiB in the storm; "
                  f"{refused} of 4000 refused; worst probe {r['probe_worst_ms']} ms",
                  file=sys.stderr)
        finally:
            self.assertEqual(srv.stop(), 0)


if __name__ == "__main__":
    unittest.main()
