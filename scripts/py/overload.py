#!/usr/bin/python3
"""Closed-loop overload generator for /v1/precode: C clients post the same request back to
back for D seconds (a 503 is retried at once, the worst case for the server) and the latency of
each status class is reported. Loopback only.

    overload.py URL BODY_FILE [--clients C] [--duration D]
"""
import argparse
import http.client
import json
import threading
import time
import urllib.parse


def pct(xs, p):
    if not xs:
        return float("nan")
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(p / 100 * len(xs)))]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("url")
    ap.add_argument("body")
    ap.add_argument("--clients", type=int, default=8)
    ap.add_argument("--duration", type=float, default=10.0)
    a = ap.parse_args()
    u = urllib.parse.urlparse(a.url)
    assert u.hostname in ("127.0.0.1", "localhost", "::1"), "loopback only"
    body = open(a.body, "rb").read()
    lat = {}
    retry_after_missing = [0]
    lock = threading.Lock()
    end = time.time() + a.duration

    def client():
        conn = http.client.HTTPConnection(u.hostname, u.port, timeout=60)
        while time.time() < end:
            t0 = time.perf_counter()
            try:
                conn.request("POST", u.path, body=body, headers={"Content-Type": "application/json"})
                r = conn.getresponse()
                r.read()
                status = r.status
                if status == 503 and not r.getheader("Retry-After"):
                    with lock:
                        retry_after_missing[0] += 1
                if r.getheader("Connection", "").lower() == "close":
                    conn.close()
                    conn = http.client.HTTPConnection(u.hostname, u.port, timeout=60)
            except (OSError, http.client.HTTPException) as e:
                status = "error:" + type(e).__name__
                conn.close()
                conn = http.client.HTTPConnection(u.hostname, u.port, timeout=60)
            dt = (time.perf_counter() - t0) * 1e3
            with lock:
                lat.setdefault(status, []).append(dt)
        conn.close()

    threads = [threading.Thread(target=client) for _ in range(a.clients)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    out = {"clients": a.clients, "duration_s": a.duration, "retry_after_missing": retry_after_missing[0],
           "statuses": {}}
    for status, xs in sorted(lat.items(), key=lambda kv: str(kv[0])):
        out["statuses"][str(status)] = {"count": len(xs), "p50_ms": round(pct(xs, 50), 2),
                                        "p99_ms": round(pct(xs, 99), 2), "max_ms": round(max(xs), 2)}
    print(json.dumps(out))


if __name__ == "__main__":
    main()
