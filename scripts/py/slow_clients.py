#!/usr/bin/env python3
"""Slow clients against a hetuav-server, with health probes and plans beside them.

Opens STALLED connections that send half a request header and go silent, and DRIBBLING ones
that send half a header and then one byte every --dribble-period seconds, and holds them for
--hold seconds. Meanwhile /livez is probed every --probe-period seconds (a new connection each
time, as a kubelet does) and, with --plan FILE, /v1/plan is posted once per probe. Prints one
JSON object: probe latencies (worst, p50), plan statuses, and for the slow connections how many
the server closed and after how long (the header deadline).

  slow_clients.py URL [--stalled 500] [--dribbling 50] [--hold 15] [--plan plan.json]
                      [--admin URL]   (probe the admin port's /livez instead)
"""
import argparse
import json
import resource
import selectors
import socket
import statistics
import sys
import threading
import time
import urllib.parse

HALF = b"POST /v1/plan HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\nX-Slow: "


def raise_nofile():
    soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
    if soft < hard:
        resource.setrlimit(resource.RLIMIT_NOFILE, (hard, hard))


def http_once(host, port, method, path, body=None, timeout=10.0):
    """One request on a fresh connection: (status, seconds). Status 0: no answer."""
    t0 = time.monotonic()
    try:
        with socket.create_connection((host, port), timeout=timeout) as c:
            head = f"{method} {path} HTTP/1.1\r\nHost: x\r\nConnection: close\r\n"
            if body is not None:
                head += f"Content-Type: application/json\r\nContent-Length: {len(body)}\r\n"
            c.sendall(head.encode() + b"\r\n" + (body or b""))
            data = b""
            while b"\r\n" not in data:
                chunk = c.recv(4096)
                if not chunk:
                    break
                data += chunk
            status = int(data.split(b" ", 2)[1]) if data.startswith(b"HTTP/1.1 ") else 0
            while c.recv(65536):
                pass
    except OSError:
        status = 0
    return status, time.monotonic() - t0


class SlowConnections:
    """The slow connections, driven by one selector thread."""

    def __init__(self, host, port, stalled, dribbling, period):
        self.period = period
        self.sel = selectors.DefaultSelector()
        self.opened = {}
        self.closed_after = []
        self.refused = 0
        self.failed_open = 0
        self.stop = threading.Event()
        for i in range(stalled + dribbling):
            try:
                c = socket.create_connection((host, port), timeout=5)
                c.sendall(HALF)
            except OSError:
                self.failed_open += 1
                continue
            c.setblocking(False)
            self.opened[c] = (time.monotonic(), i >= stalled)
            self.sel.register(c, selectors.EVENT_READ)
        self.thread = threading.Thread(target=self.run, daemon=True)
        self.thread.start()

    def run(self):
        next_drip = time.monotonic() + self.period
        while not self.stop.is_set():
            for key, _ in self.sel.select(timeout=0.05):
                c = key.fileobj
                try:
                    data = c.recv(65536)
                except OSError:
                    data = b""
                if data.startswith(b"HTTP/1.1 503"):
                    self.refused += 1
                if not data:
                    self.sel.unregister(c)
                    self.closed_after.append(time.monotonic() - self.opened.pop(c)[0])
                    c.close()
            if time.monotonic() >= next_drip:
                next_drip += self.period
                for c, (_, dribbles) in list(self.opened.items()):
                    if dribbles:
                        try:
                            c.send(b"a")
                        except OSError:
                            pass

    def close(self):
        self.stop.set()
        self.thread.join()
        for c in self.opened:
            c.close()


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("url")
    ap.add_argument("--stalled", type=int, default=500)
    ap.add_argument("--dribbling", type=int, default=50)
    ap.add_argument("--dribble-period", type=float, default=0.5)
    ap.add_argument("--hold", type=float, default=15.0)
    ap.add_argument("--probe-period", type=float, default=0.5)
    ap.add_argument("--plan", help="a /v1/plan body to post once per probe")
    ap.add_argument("--admin", help="probe this URL's /livez instead of the data port's")
    a = ap.parse_args()
    raise_nofile()
    u = urllib.parse.urlparse(a.url)
    p = urllib.parse.urlparse(a.admin) if a.admin else u
    plan = open(a.plan, "rb").read() if a.plan else None
    t_start = time.monotonic()
    slow = SlowConnections(u.hostname, u.port, a.stalled, a.dribbling, a.dribble_period)
    opened_in = time.monotonic() - t_start
    probes, plans = [], {}
    t_end = time.monotonic() + a.hold
    while time.monotonic() < t_end:
        t0 = time.monotonic()
        st, dt = http_once(p.hostname, p.port, "GET", "/livez")
        probes.append((st, dt, t0 - t_start))
        if plan is not None:
            st, _ = http_once(u.hostname, u.port, "POST", "/v1/plan", plan)
            plans[str(st)] = plans.get(str(st), 0) + 1
        time.sleep(max(0.0, a.probe_period - (time.monotonic() - t0)))
    slow.close()
    lat = [dt for _, dt, _ in probes]
    closed = sorted(slow.closed_after)
    out = {
        "stalled": a.stalled, "dribbling": a.dribbling, "hold_s": a.hold,
        "opened": len(slow.opened) + len(closed), "failed_to_open": slow.failed_open,
        "open_seconds": round(opened_in, 3),
        "probes": len(probes), "probe_statuses": sorted({s for s, _, _ in probes}),
        "probe_worst_ms": round(1e3 * max(lat), 2) if lat else None,
        "probe_p50_ms": round(1e3 * statistics.median(lat), 2) if lat else None,
        "probe_worst_at_s": round(max(probes, key=lambda x: x[1])[2], 2) if probes else None,
        "plans": plans,
        "closed_by_server": len(closed), "refused_503": slow.refused,
        "closed_after_s": {"min": round(closed[0], 2), "median": round(statistics.median(closed), 2),
                           "max": round(closed[-1], 2)} if closed else None,
    }
    json.dump(out, sys.stdout)
    print()


if __name__ == "__main__":
    main()
