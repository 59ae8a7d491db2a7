"""hetuav.Client (python/hetuav) against the real hetuav-server (every route, problems as
ApiError) and against a stand-in server (retries after 503 + Retry-After, connection errors)."""
import http.server
import json
import os
import sys
import threading
import time
import unittest

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "service"))

import hetuav  # noqa: E402  (PYTHONPATH=build/python: fails when the package was not built)
from harness import SCENARIOS_DIR, Server, free_port  # noqa: E402

SMALL = {
    "uavs": [{"position_m": [100, 100, 100], "coverage_m": 60, "capacity": 2}],
    "gts": [{"position_m": [110, 100, 0]}, {"position_m": [90, 120, 0]}],
    "eves": [{"position_m": [130, 100, 0]}],
    "channel_seed": 4,
}


def plan_request():
    with open(os.path.join(SCENARIOS_DIR, "paper-4uav.json"), encoding="utf-8") as f:
        s = json.load(f)
    return {"policy": "testpol", "area_m": s["params"]["area_m"], "uavs": s["uavs"],
            "gts": s["gts"], "eves": s["eves"]}


class ClientTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.srv = Server("--no-access-log")
        cls.c = hetuav.Client(f"http://127.0.0.1:{cls.srv.port}", timeout=30)

    @classmethod
    def tearDownClass(cls):
        cls.srv.stop()

    def test_every_route(self):
        self.assertTrue(self.c.livez())
        self.assertTrue(self.c.readyz())
        self.assertIn("hetuav_http_requests_total", self.c.metrics())
        self.assertEqual([p["name"] for p in self.c.policies()], ["testpol"])
        self.assertIn("paper-4uav", [s["name"] for s in self.c.scenarios()])
        self.assertEqual(len(self.c.scenario("paper-4uav")["uavs"]), 4)
        for method in ("s2dc", "mrt", "zf"):
            with self.subTest(method=method):
                r = self.c.precode({**SMALL, "options": {"method": method}})
                self.assertEqual(r["method"], method)
                self.assertGreaterEqual(r["objective_bps_hz"], 0.0)
        pre = self.c.precode({**SMALL, "options": {"method": "mrt"}})
        ev = self.c.evaluate({**SMALL, "precoders": [{"common": u["common"], "private": u["private"]}
                                                      for u in pre["uavs"]]})
        self.assertAlmostEqual(ev["objective_bps_hz"], pre["objective_bps_hz"], places=9)
        plan = self.c.plan(plan_request())
        self.assertEqual(len(plan["actions"]), 4)
        self.assertTrue(all(a["masked_actions"] >= 0 for a in plan["actions"]))

    def test_problems_raise_api_error_with_code_and_pointer(self):
        bad = {**SMALL, "uavs": [{**SMALL["uavs"][0], "coverage_m": "60"}]}
        with self.assertRaises(hetuav.ApiError) as cm:
            self.c.precode(bad)
        e = cm.exception
        self.assertEqual((e.status, e.code, e.pointer), (400, "invalid_type", "/uavs/0/coverage_m"))
        self.assertRegex(e.request_id, r"^py-\d+-\d+$")
        self.assertIn("/uavs/0/coverage_m", str(e))
        with self.assertRaises(hetuav.ApiError) as cm:
            self.c.scenario("nope")
        self.assertEqual((cm.exception.status, cm.exception.code), (404, "unknown_scenario"))
        with self.assertRaises(hetuav.ApiError) as cm:
            self.c.plan({**plan_request(), "mask": "yes"})
        self.assertEqual((cm.exception.code, cm.exception.pointer), ("invalid_type", "/mask"))

    def test_bad_arguments_raise_value_error(self):
        for kwargs, name in (({"base_url": "ftp://x"}, "base_url"), ({"timeout": -1}, "timeout"),
                             ({"retries": 1.5}, "retries")):
            with self.assertRaisesRegex(ValueError, name):
                hetuav.Client(**kwargs)
        with self.assertRaisesRegex(ValueError, "dict"):
            self.c.precode([1, 2])
        with self.assertRaisesRegex(ValueError, "name"):
            self.c.scenario("a/b")


class StandIn(http.server.BaseHTTPRequestHandler):
    """Answers the scripted statuses in order (503s with Retry-After, then 200)."""
    script = []
    seen = []

    def do_POST(self):
        self.rfile.read(int(self.headers.get("Content-Length", 0)))
        StandIn.seen.append((time.monotonic(), self.headers.get("X-Request-Id")))
        status, retry_after = StandIn.script.pop(0) if StandIn.script else (200, None)
        if status == "slow":  # answers after the client's timeout
            time.sleep(1.0)
            status = 200
        body = (b'{"ok": true}\n' if status == 200 else
                b'{"type": "x", "title": "busy", "status": 503, "code": "saturated", "detail": "busy"}\n')
        self.send_response(status)
        self.send_header("Content-Type", "application/json" if status == 200 else "application/problem+json")
        if retry_after is not None:
            self.send_header("Retry-After", retry_after)
        self.send_header("Content-Length", str(len(body)))
        self.end_headers()
        self.wfile.write(body)

    def log_message(self, *args):
        pass


class RetryTest(unittest.TestCase):
    def setUp(self):
        self.httpd = http.server.ThreadingHTTPServer(("127.0.0.1", 0), StandIn)
        threading.Thread(target=self.httpd.serve_forever, daemon=True).start()
        self.url = f"http://127.0.0.1:{self.httpd.server_address[1]}"
        StandIn.seen = []

    def tearDown(self):
        self.httpd.shutdown()
        self.httpd.server_close()

    def test_a_503_is_retried_after_its_retry_after(self):
        StandIn.script = [(503, "1"), (200, None)]
        c = hetuav.Client(self.url, retries=2)
        self.assertEqual(c.precode(SMALL), {"ok": True})
        self.assertEqual(len(StandIn.seen), 2)
        self.assertGreaterEqual(StandIn.seen[1][0] - StandIn.seen[0][0], 1.0)
        self.assertEqual(StandIn.seen[0][1], StandIn.seen[1][1])  # one request id for the retries
        self.assertEqual((c.stats["retries"], c.stats["saturated"]), (1, 1))

    def test_no_retry_beyond_the_budget_or_the_cap(self):
        StandIn.script = [(503, "120")]
        c = hetuav.Client(self.url, retries=3, max_retry_after_s=30)
        with self.assertRaises(hetuav.ApiError) as cm:
            c.precode(SMALL)
        self.assertEqual((cm.exception.status, cm.exception.code), (503, "saturated"))
        self.assertEqual(len(StandIn.seen), 1)
        StandIn.script = [(503, "1")] * 5
        c = hetuav.Client(self.url, retries=1)
        with self.assertRaises(hetuav.ApiError):
            c.precode(SMALL)
        self.assertEqual(len(StandIn.seen), 3)  # 1 + the one retry

    def test_a_timeout_is_not_retried(self):
        # The server may still be solving: a second copy would queue a second solve.
        StandIn.script = [("slow", None)]
        c = hetuav.Client(self.url, timeout=0.3, retries=3)
        with self.assertRaisesRegex(hetuav.TransportError, "no answer within"):
            c.precode(SMALL)
        self.assertEqual(len(StandIn.seen), 1)

    def test_connection_errors_end_in_transport_error(self):
        c = hetuav.Client(f"http://127.0.0.1:{free_port()}", retries=2, backoff_s=0.01)
        with self.assertRaises(hetuav.TransportError):
            c.livez()
        self.assertEqual(c.stats["connection_errors"], 3)


if __name__ == "__main__":
    unittest.main()
