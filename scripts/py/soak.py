"""Soak test of a running hetuav-server: mixed plan/precode/evaluate traffic at a fixed,
sustainable rate for a bounded time; per-window latency percentiles per route, status counts,
the server's resident memory at the start (after warm-up) and the end. Prints a markdown report
and exits 1 on any 5xx, transport error or a resident-memory growth above the limit.

  soak.py URL PID MINUTES OUT_DIR   (scripts/soak starts the server and calls this)
"""
import http.client
import json
import os
import random
import sys
import threading
import time

url, pid, minutes, out = sys.argv[1], int(sys.argv[2]), float(sys.argv[3]), sys.argv[4]
host, port = url.replace("http://", "").split(":")
port = int(port)
WINDOW_S = 60.0 if minutes >= 3 else 15.0
WARMUP_S = min(30.0, minutes * 60 / 10)
# Resident memory: per-thread engines and malloc arenas fill during the first minutes (every
# HTTP worker thread gets its own); "flat" is judged on the second half of the run.
RSS_GROWTH_LIMIT = 0.05  # fraction of the resident set at half time

scenario = json.load(open("scenarios/paper-4uav.json"))
rng = random.Random(7)


def jitter(p, r):
    return [p[0] + rng.uniform(-r, r), p[1] + rng.uniform(-r, r), p[2]]


def plan_body():
    return {"policy": "demo-random", "area_m": scenario["params"]["area_m"],
            "uavs": [{**u, "position_m": jitter(u["position_m"], 20)} for u in scenario["uavs"]],
            "gts": scenario["gts"], "eves": scenario["eves"], "mode": "sample",
            "seed": rng.randrange(1 << 30)}


def precode_body(method, spread=15.0):
    return {"uavs": [{"position_m": jitter([100, 100, 100], spread), "coverage_m": 60, "capacity": 2},
                     {"position_m": jitter([160, 100, 100], spread), "coverage_m": 60, "capacity": 1}],
            "gts": [{"position_m": [110, 100, 0]}, {"position_m": [90, 120, 0]},
                    {"position_m": [170, 90, 0]}],
            "eves": [{"position_m": [130, 100, 0]}], "channel_seed": rng.randrange(1000),
            "options": {"method": method, **({"deadline_ms": 2000} if method == "s2dc" else {})}}


def evaluate_body():
    b = precode_body("mrt")
    b.pop("options")
    b["assignment"] = [[0, 1], [2]]  # the association the precoders fit (not the greedy one)
    b["precoders"] = [{"common": [[1, 0], [0, 0]], "private": [[[3, 0], [0, 1]], [[0, 1], [2, 0]]]},
                      {"common": [[0.5, 0], [0, 0.5]], "private": [[[4, 0], [1, 0]]]}]
    return b


# route -> (requests per second, body factory); s2dc is capped by its solve time (~0.1-0.5 s).
MIX = [("/v1/plan", 150.0, plan_body),
       ("/v1/precode", 40.0, lambda: precode_body(rng.choice(["mrt", "zf"]))),
       ("/v1/precode#s2dc", 1.0, lambda: precode_body("s2dc")),
       ("/v1/evaluate", 40.0, evaluate_body),
       ("/livez", 5.0, None)]

lock = threading.Lock()
records = []  # (t, route, status, ms)
errors = []
start = time.monotonic()
end = start + minutes * 60.0


def rss_kib():
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    return 0


def worker(route, rate, body):
    conn = http.client.HTTPConnection(host, port, timeout=30)
    path = route.split("#")[0]
    period = 1.0 / rate
    nxt = time.monotonic()
    while True:
        now = time.monotonic()
        if now >= end:
            break
        if now < nxt:
            time.sleep(nxt - now)
        nxt += period
        t0 = time.monotonic()
        try:
            if body is None:
                conn.request("GET", path)
            else:
                conn.request("POST", path, body=json.dumps(body()),
                             headers={"Content-Type": "application/json"})
            r = conn.getresponse()
            r.read()
            status = r.status
        except (OSError, http.client.HTTPException) as e:
            status = f"{type(e).__name__}"
            with lock:
                errors.append((round(t0 - start, 1), route, repr(e)))
            conn.close()
            conn = http.client.HTTPConnection(host, port, timeout=30)
        with lock:
            records.append((t0 - start, route, status, (time.monotonic() - t0) * 1000.0))
        if time.monotonic() > nxt + 1.0:  # falling behind: do not burst to catch up
            nxt = time.monotonic()
    conn.close()


threads = [threading.Thread(target=worker, args=m, daemon=True) for m in MIX]
for t in threads:
    t.start()
time.sleep(WARMUP_S)
rss_start = rss_kib()
rss_samples = []
rss_mid = None
while time.monotonic() < end:
    time.sleep(min(5.0, max(0.0, end - time.monotonic())))
    rss_samples.append((round(time.monotonic() - start), rss_kib()))
    if rss_mid is None and time.monotonic() - start >= minutes * 30.0:
        rss_mid = rss_samples[-1][1]
for t in threads:
    t.join(timeout=60)
rss_end = rss_kib()


def pct(v, q):
    v = sorted(v)
    return v[min(len(v) - 1, int(q * len(v)))] if v else float("nan")


routes = [m[0] for m in MIX]
windows = int((minutes * 60.0 + WINDOW_S - 1) // WINDOW_S)
lines = [f"# soak: {minutes:g} min on loopback, {os.cpu_count()} cores, target rates "
         + ", ".join(f"{r} {q:g}/s" for r, q, _ in MIX), ""]
lines.append("| window | " + " | ".join(f"{r} n / p50 / p99 ms" for r in routes) + " |")
lines.append("|---|" + "---|" * len(routes))
for w in range(windows):
    row = [f"{int(w * WINDOW_S)}-{int((w + 1) * WINDOW_S)} s"]
    for r in routes:
        ms = [x[3] for x in records if x[1] == r and w * WINDOW_S <= x[0] < (w + 1) * WINDOW_S]
        row.append(f"{len(ms)} / {pct(ms, 0.5):.1f} / {pct(ms, 0.99):.1f}")
    lines.append("| " + " | ".join(row) + " |")
statuses = {}
for _, r, s, _ in records:
    statuses.setdefault(r, {}).setdefault(str(s), 0)
    statuses[r][str(s)] += 1
five = sum(n for st in statuses.values() for s, n in st.items() if s.startswith("5"))
rss_mid = rss_mid or rss_start
growth = (rss_end - rss_mid) / max(rss_mid, 1)
lines += ["", "statuses: " + json.dumps(statuses),
          f"requests: {len(records)}, 5xx: {five}, transport errors: {len(errors)}",
          f"resident memory: {rss_start / 1024:.1f} MiB after {WARMUP_S:.0f} s warm-up, "
          f"{rss_mid / 1024:.1f} MiB at half time, {rss_end / 1024:.1f} MiB at the end "
          f"(second half {100 * growth:+.1f} %, limit {100 * RSS_GROWTH_LIMIT:.0f} %), "
          f"max {max([s for _, s in rss_samples] or [rss_end]) / 1024:.1f} MiB"]
report = "\n".join(lines) + "\n"
print(report)
os.makedirs(out, exist_ok=True)
with open(os.path.join(out, "soak.md"), "w") as f:
    f.write(report)
with open(os.path.join(out, "rss.csv"), "w") as f:
    f.write("t_s,rss_kib\n" + "".join(f"{t},{s}\n" for t, s in rss_samples))
for e in errors[:10]:
    print("error:", e, file=sys.stderr)
ok = five == 0 and not errors and growth <= RSS_GROWTH_LIMIT
sys.exit(0 if ok else 1)
