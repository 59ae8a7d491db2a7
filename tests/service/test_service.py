"""Service tests: the real hetuav-server binary, every route, every error class (code and
pointer pinned), body-limit bypasses, concurrency, overload, drain and reload. Every response
is checked against openapi.yaml (harness.CONTRACT)."""
import concurrent.futures as cf
import copy
import json
import os
import re
import shutil
import signal
import socket
import subprocess
import tempfile
import threading
import time
import unittest

from harness import CONTRACT, POLICY_DIR, SCENARIOS_DIR, Server, free_port

SMALL = {
    "uavs": [{"position_m": [100, 100, 100], "coverage_m": 60, "capacity": 2},
             {"position_m": [160, 100, 100], "coverage_m": 60, "capacity": 1}],
    "gts": [{"position_m": [110, 100, 0]}, {"position_m": [90, 120, 0]}, {"position_m": [170, 90, 0]}],
    "eves": [{"position_m": [130, 100, 0]}],
    "channel_seed": 4,
}

GIVEN = {
    "antennas": 2, "max_power_w": 35.0, "noise_psd_dbm_hz": -170.0, "bandwidth_hz": 1.0e6,
    "uavs": [{"position_m": [175, 175, 100], "coverage_m": 50, "capacity": 5}],
    "gts": [{"position_m": [160, 170, 0]}],
    "eves": [{"position_m": [300, 20, 0]}],
    "channels": {"gt": [[[[1e-5, 2e-6], [3e-6, -1e-6]]]], "eve": [[[[1e-7, 0], [0, 1e-7]]]]},
    "assignment": [[0]],
    "options": {"method": "s2dc", "max_iterations": 30, "tolerance": 1e-4, "deadline_ms": 2000},
}


def scenario_request(name, **extra):
    with open(os.path.join(SCENARIOS_DIR, name + ".json"), encoding="utf-8") as f:
        s = json.load(f)
    req = {"antennas": s["params"]["antennas"], "uavs": s["uavs"], "gts": s["gts"],
           "eves": s["eves"], "channel_seed": 30}
    req.update(extra)
    return req


def plan_request(**extra):
    with open(os.path.join(SCENARIOS_DIR, "paper-4uav.json"), encoding="utf-8") as f:
        s = json.load(f)
    req = {"policy": "testpol", "area_m": s["params"]["area_m"], "uavs": s["uavs"],
           "gts": s["gts"], "eves": s["eves"], "mode": "greedy", "seed": 1}
    req.update(extra)
    return req


def without_timing(resp_json):
    j = copy.deepcopy(resp_json)
    j["solver"].pop("solve_ms", None)
    return j


class ServiceTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.srv = Server("--solver-workers", "1", "--solver-queue", "8", "--http-threads", "24",
                         "--max-queue-wait-ms", "60000", "--max-deadline-ms", "60000")

    @classmethod
    def tearDownClass(cls):
        code = cls.srv.stop()
        assert code == 0, f"server exited {code}"

    def problem(self, resp, status, code, pointer=None):
        self.assertEqual(resp.status, status, resp.body)
        self.assertEqual(resp.content_type, "application/problem+json")
        j = resp.json()
        self.assertEqual(j["code"], code, j)
        self.assertEqual(j["status"], status)
        self.assertTrue(j["type"].endswith(code.replace("_", "-")))
        if pointer is not None:
            self.assertEqual(j.get("pointer"), pointer, j)
        return j

    # ---- routes --------------------------------------------------------------------------
    def test_health_ready_metrics(self):
        self.assertEqual(self.srv.get("/livez").json(), {"status": "ok"})
        r = self.srv.get("/readyz").json()
        self.assertEqual(r["status"], "ready")
        self.assertEqual(r["policies"], 1)
        m = self.srv.get("/metrics")
        self.assertEqual(m.status, 200)
        self.assertTrue(m.content_type.startswith("text/plain"))
        text = m.body.decode()
        for name in ["hetuav_http_requests_total", "hetuav_http_request_duration_seconds_bucket",
                     "hetuav_solves_in_flight", "hetuav_solves_queued", "hetuav_inference_seconds",
                     "hetuav_rejections_total", "hetuav_ready 1", "hetuav_policies_loaded 1"]:
            self.assertIn(name, text)
        self.assertIn('hetuav_http_requests_total{route="/livez",code="200"}', text)

    def test_head_is_served(self):
        r = self.srv.request("HEAD", "/livez", check=False)
        self.assertEqual(r.status, 200)
        self.assertEqual(r.body, b"")

    def test_request_id_echoed_or_generated(self):
        r = self.srv.get("/livez", headers={"X-Request-Id": "sim-42.slot-7"})
        self.assertEqual(r.headers["x-request-id"], "sim-42.slot-7")
        r = self.srv.get("/livez", headers={"X-Request-Id": "bad id with spaces"})
        self.assertRegex(r.headers["x-request-id"], r"^[0-9a-f]{16}$")
        r = self.srv.get("/livez")
        self.assertRegex(r.headers["x-request-id"], r"^[0-9a-f]{16}$")

    def test_policies_and_scenarios(self):
        p = self.srv.get("/v1/policies").json()["policies"]
        self.assertEqual([x["name"] for x in p], ["testpol"])
        self.assertEqual(p[0]["agents"], 4)
        self.assertNotIn("test_vectors", p[0])
        names = [s["name"] for s in self.srv.get("/v1/scenarios").json()["scenarios"]]
        self.assertIn("paper-4uav", names)
        s = self.srv.get("/v1/scenarios/paper-4uav").json()
        self.assertEqual(len(s["uavs"]), 4)
        self.problem(self.srv.get("/v1/scenarios/nope"), 404, "unknown_scenario")

    def test_precode_every_method(self):
        for method in ["s2dc", "mrt", "zf", "direct"]:
            r = self.srv.post("/v1/precode", {**SMALL, "options": {"method": method}})
            self.assertEqual(r.status, 200, r.body)
            j = r.json()
            self.assertEqual(j["method"], method)
            self.assertIn(j["status"], ["converged", "max_iterations"])
            self.assertGreater(j["objective_bps_hz"], 0.0)
            self.assertEqual(len(j["uavs"]), 2)
            for u in j["uavs"]:
                self.assertLessEqual(u["power_w"], 35.0 * (1 + 1e-6))
                self.assertEqual(len(u["private"]), len(u["served_gts"]))
        # S2DC is at least the matched filter on this instance.
        f = {m: self.srv.post("/v1/precode", {**SMALL, "options": {"method": m}}).json()["objective_bps_hz"]
             for m in ["s2dc", "mrt"]}
        self.assertGreaterEqual(f["s2dc"], f["mrt"] * (1 - 1e-9))

    def test_precode_given_channels_and_warm_start(self):
        r = self.srv.post("/v1/precode", GIVEN).json()
        self.assertFalse(r["channels_generated"])
        warm = {**GIVEN, "warm_start": {"uavs": [{"common": u["common"], "private": u["private"]}
                                                 for u in r["uavs"]]}}
        w = self.srv.post("/v1/precode", warm).json()
        self.assertGreaterEqual(w["objective_bps_hz"], r["objective_bps_hz"] * (1 - 1e-6))

    def test_precode_no_served_gts(self):
        req = copy.deepcopy(SMALL)
        req["gts"] = [{"position_m": [390, 390, 0]}]
        j = self.srv.post("/v1/precode", req).json()
        self.assertEqual(j["status"], "no_served_gts")
        self.assertEqual(j["objective_bps_hz"], 0.0)
        self.assertIsNone(j["gts"][0]["uav"])

    def test_precode_deadline_returns_best_iterate(self):
        req = scenario_request("paper-4uav", options={"deadline_ms": 1})
        r = self.srv.post("/v1/precode", req)
        self.assertEqual(r.status, 200, r.body)
        j = r.json()
        self.assertEqual(j["status"], "deadline")
        for u in j["uavs"]:
            self.assertLessEqual(u["power_w"], 35.0 * (1 + 1e-6))

    def test_evaluate_reproduces_precode_objective(self):
        pre = self.srv.post("/v1/precode", SMALL).json()
        ev_req = {**SMALL, "precoders": [{"common": u["common"], "private": u["private"]}
                                          for u in pre["uavs"]]}
        ev = self.srv.post("/v1/evaluate", ev_req).json()
        self.assertAlmostEqual(ev["objective_bps_hz"], pre["objective_bps_hz"], delta=1e-9)
        self.assertTrue(ev["feasible"])
        # Twice the amplitude = 4x the power: infeasible, and reported so.
        big = copy.deepcopy(ev_req)
        for p in big["precoders"]:
            p["common"] = [[2 * a, 2 * b] for a, b in p["common"]]
            p["private"] = [[[2 * a, 2 * b] for a, b in v] for v in p["private"]]
        ev2 = self.srv.post("/v1/evaluate", big).json()
        self.assertFalse(ev2["feasible"])
        # The violation is the largest relative excess over the 35 W budget (the optimum need
        # not use the whole budget: power toward an Eve can cost secrecy).
        used = max(u["power_w"] for u in pre["uavs"]) / 35.0
        self.assertGreater(used, 0.0)
        self.assertAlmostEqual(ev2["power_violation"], 4.0 * used - 1.0, delta=1e-6)
        bad = copy.deepcopy(ev_req)
        bad["precoders"][1]["private"] = []
        self.problem(self.srv.post("/v1/evaluate", bad), 400, "invalid_dimension", "/precoders/1/private")
        self.problem(self.srv.post("/v1/evaluate", SMALL), 400, "missing_field", "/precoders")

    def test_plan_greedy_and_sample(self):
        j = self.srv.post("/v1/plan", plan_request(mask=False)).json()
        self.assertEqual(j["policy"], "testpol")
        self.assertEqual(len(j["actions"]), 4)
        for a in j["actions"]:
            probs = a["probabilities"]
            self.assertEqual(len(probs), 25)
            self.assertAlmostEqual(sum(probs), 1.0, delta=1e-5)
            self.assertEqual(a["action"], max(range(25), key=lambda i: probs[i]))
            self.assertEqual(a["masked_actions"], 0)
        # Safe actions by default: a UAV at the border has its outward moves masked.
        edge = plan_request()
        edge["uavs"][0]["position_m"] = [0, 200, 100]
        masked = self.srv.post("/v1/plan", edge).json()["actions"][0]
        self.assertGreater(masked["masked_actions"], 0)
        self.assertGreaterEqual(masked["next_position_m"][0], 0)
        self.problem(self.srv.post("/v1/plan", plan_request(mask="yes")), 400, "invalid_type", "/mask")
        self.problem(self.srv.post("/v1/plan", plan_request(mask=None)), 400, "invalid_type", "/mask")
        self.problem(self.srv.post("/v1/plan", plan_request(collision_m=-1)), 400, "out_of_range",
                     "/collision_m")
        self.problem(self.srv.post("/v1/plan", plan_request(collision_m="5")), 400, "invalid_type",
                     "/collision_m")
        # A larger d_c masks more: a UAV 20 m from another loses the moves that end near it.
        near = plan_request()
        near["uavs"][1]["position_m"] = [near["uavs"][0]["position_m"][0] + 20,
                                         near["uavs"][0]["position_m"][1], 100]
        base = self.srv.post("/v1/plan", near).json()["actions"][0]["masked_actions"]
        wide = self.srv.post("/v1/plan", {**near, "collision_m": 30}).json()["actions"][0]["masked_actions"]
        self.assertGreater(wide, base)
        s1 = self.srv.post("/v1/plan", plan_request(mode="sample", seed=9)).json()
        s2 = self.srv.post("/v1/plan", plan_request(mode="sample", seed=9)).json()
        self.assertEqual([a["action"] for a in s1["actions"]], [a["action"] for a in s2["actions"]])
        self.problem(self.srv.post("/v1/plan", plan_request(policy="nope")), 404, "unknown_policy", "/policy")
        self.problem(self.srv.post("/v1/plan", plan_request(mode="best")), 400, "invalid_value", "/mode")
        # previous_action: a move of the policy's encoding (25 here), else 400 at its pointer.
        moved = plan_request()
        moved["uavs"] = copy.deepcopy(moved["uavs"])
        moved["uavs"][1]["previous_action"] = 23
        self.assertEqual(self.srv.post("/v1/plan", moved).status, 200)
        moved["uavs"][1]["previous_action"] = 25
        self.problem(self.srv.post("/v1/plan", moved), 400, "invalid_value", "/uavs/1/previous_action")
        moved["uavs"][1]["previous_action"] = "east"
        self.problem(self.srv.post("/v1/plan", moved), 400, "invalid_type", "/uavs/1/previous_action")

    # ---- one test per bad-input class (code and pointer pinned) ---------------------------
    def test_bad_inputs(self):
        def with_(path, value):
            req = copy.deepcopy(SMALL)
            node = req
            for key in path[:-1]:
                node = node[key]
            if value is KeyError:
                del node[path[-1]]
            else:
                node[path[-1]] = value
            return req

        cases = [
            ("missing field", with_(["uavs"], KeyError), "missing_field", "/uavs"),
            ("unknown field", {**SMALL, "antenas": 2}, "unknown_field", "/antenas"),
            ("wrong type", with_(["uavs", 0, "coverage_m"], "60"), "invalid_type", "/uavs/0/coverage_m"),
            ("negative power", {**SMALL, "max_power_w": -1}, "out_of_range", "/max_power_w"),
            ("zero power", {**SMALL, "max_power_w": 0}, "out_of_range", "/max_power_w"),
            ("antennas 0", {**SMALL, "antennas": 0}, "out_of_range", "/antennas"),
            ("antennas 65", {**SMALL, "antennas": 65}, "out_of_range", "/antennas"),
            ("fractional antennas", {**SMALL, "antennas": 2.5}, "invalid_type", "/antennas"),
            ("negative capacity", with_(["uavs", 1, "capacity"], -1), "out_of_range", "/uavs/1/capacity"),
            ("position outside box", with_(["gts", 2, "position_m"], [1e9, 0, 0]), "out_of_range",
             "/gts/2/position_m/0"),
            ("position of 2", with_(["eves", 0, "position_m"], [1, 2]), "invalid_dimension",
             "/eves/0/position_m"),
            ("too many UAVs", {**SMALL, "uavs": SMALL["uavs"] * 33}, "too_many", "/uavs"),
            ("too many Eves", {**SMALL, "eves": [{"position_m": [1, 1, 0]}] * 257}, "too_many", "/eves"),
            ("assignment over capacity", {**SMALL, "assignment": [[0, 1], [1, 2]]}, "invalid_assignment", None),
            ("assignment out of coverage", {**SMALL, "assignment": [[2], []]}, "invalid_assignment", None),
            ("unknown method", {**SMALL, "options": {"method": "sdp"}}, "invalid_value", "/options/method"),
            ("deadline 0", {**SMALL, "options": {"deadline_ms": 0}}, "out_of_range", "/options/deadline_ms"),
            ("channels wrong M", {**GIVEN, "channels": {"gt": [[[[1, 0], [0, 0], [0, 0]]]],
                                                        "eve": GIVEN["channels"]["eve"]}},
             "invalid_dimension", "/channels/gt/0/0"),
            ("channels wrong GT count", {**GIVEN, "channels": {"gt": [[]], "eve": GIVEN["channels"]["eve"]}},
             "invalid_dimension", "/channels/gt/0"),
            ("channel_seed with channels", {**GIVEN, "channel_seed": 3}, "invalid_value", "/channel_seed"),
            ("noise_w and noise_dbm", {**SMALL, "noise_w": 1e-14, "noise_dbm": -110}, "invalid_value",
             "/noise_w"),
            ("noise_w with a PSD", {**SMALL, "noise_w": 1e-14, "bandwidth_hz": 1e6}, "invalid_value",
             "/noise_w"),
            ("noise_w zero", {**SMALL, "noise_w": 0}, "out_of_range", "/noise_w"),
            ("noise_w as a string", {**SMALL, "noise_w": "1e-14"}, "invalid_type", "/noise_w"),
            ("warm start shape", {**SMALL, "warm_start": {"uavs": [{"common": [[0, 0], [0, 0]], "private": []}]}},
             "invalid_dimension", "/warm_start/uavs"),
        ]
        for name, body, code, pointer in cases:
            with self.subTest(name):
                j = self.problem(self.srv.post("/v1/precode", body), 400, code, pointer)
                self.assertTrue(j["detail"])
        # The assignment cases point into the assignment.
        j = self.srv.post("/v1/precode", {**SMALL, "assignment": [[0, 1], [1, 2]]}).json()
        self.assertTrue(j["pointer"].startswith("/assignment"), j)

    def test_malformed_bodies(self):
        h = {"Content-Type": "application/json"}
        self.problem(self.srv.post("/v1/precode", "{", headers=h), 400, "invalid_json")
        self.problem(self.srv.post("/v1/precode", "", headers=h), 400, "invalid_json")
        j = self.problem(self.srv.post("/v1/precode", "[1,2]", headers=h), 400, "invalid_type")
        self.assertNotIn("pointer", j)  # the whole document
        big = json.dumps(SMALL).replace('"coverage_m": 60', '"coverage_m": 1e400', 1)
        r = self.srv.post("/v1/precode", big, headers=h)
        self.assertEqual(r.status, 400)
        self.assertIn(r.json()["code"], ["out_of_range", "invalid_json"])
        self.problem(self.srv.post("/v1/precode", json.dumps(SMALL).replace("60", "NaN", 1), headers=h),
                     400, "invalid_json")
        self.problem(self.srv.post("/v1/precode", json.dumps(SMALL).replace("60", "Infinity", 1), headers=h),
                     400, "invalid_json")
        bad_utf8 = json.dumps({**SMALL, "options": {"method": "XX"}}).encode().replace(b"XX", b"\xff\xfe")
        self.problem(self.srv.post("/v1/precode", bad_utf8, headers=h), 400, "invalid_json")
        bad_utf8_key = json.dumps({**SMALL, "XX": 1}).encode().replace(b"XX", b"\xc3\x28")
        self.problem(self.srv.post("/v1/precode", bad_utf8_key, headers=h), 400, "invalid_json")
        deep = "[" * 100000 + "]" * 100000
        r = self.srv.post("/v1/precode", deep, headers=h)
        self.assertEqual(r.status, 400)

    def test_content_type_and_encoding(self):
        body = json.dumps(SMALL)
        self.problem(self.srv.post("/v1/precode", body, headers={"Content-Type": "text/plain"}),
                     415, "unsupported_media_type")
        self.problem(self.srv.post("/v1/precode", body), 415, "unsupported_media_type")
        self.problem(self.srv.post("/v1/precode", body, headers={"Content-Type": "application/json; charset=latin-1"}),
                     415, "unsupported_media_type")
        ok = self.srv.post("/v1/precode", {**SMALL, "options": {"method": "mrt"}},
                           headers={"Content-Type": "application/json; charset=UTF-8"})
        self.assertEqual(ok.status, 200)
        import gzip
        gz = gzip.compress(body.encode())
        self.problem(self.srv.post("/v1/precode", gz, headers={"Content-Type": "application/json",
                                                                "Content-Encoding": "gzip"}),
                     415, "unsupported_media_type")

    def test_body_limit_bypasses(self):
        # Chunked: refused before the body is read, connection closed.
        chunked = (b"POST /v1/precode HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
                   b"Transfer-Encoding: chunked\r\n\r\n5\r\n{\"a\":\r\n")
        r = self.srv.raw(chunked)
        self.problem(r, 411, "length_required")
        self.assertEqual(r.headers.get("connection"), "close")
        # No Content-Length at all.
        r = self.srv.raw(b"POST /v1/precode HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n\r\n{}")
        self.problem(r, 411, "length_required")
        # A huge declared length: 413 at once, without waiting for (or reading) the body.
        t0 = time.time()
        r = self.srv.raw(b"POST /v1/precode HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
                         b"Content-Length: 999999999999\r\n\r\n{")
        self.problem(r, 413, "payload_too_large")
        self.assertLess(time.time() - t0, 2.0)
        self.assertEqual(r.headers.get("connection"), "close")
        # Over the limit by one byte (default limit 8 MiB).
        r = self.srv.raw(b"POST /v1/precode HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
                         b"Content-Length: 8388609\r\n\r\n")
        self.problem(r, 413, "payload_too_large")
        # gzip-encoded body with a small length: refused (it would inflate past the limit).
        r = self.srv.raw(b"POST /v1/precode HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
                         b"Content-Encoding: gzip\r\nContent-Length: 3\r\n\r\nabc")
        self.problem(r, 415, "unsupported_media_type")
        # A bad Content-Length.
        r = self.srv.raw(b"POST /v1/precode HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
                         b"Content-Length: -5\r\n\r\n")
        self.assertEqual(r.status, 400)
        # Two differing Content-Length headers: ambiguous framing, 400 and closed.
        r = self.srv.raw(b"POST /v1/precode HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
                         b"Content-Length: 2\r\nContent-Length: 20\r\n\r\n{}")
        self.problem(r, 400, "bad_request")
        self.assertEqual(r.headers.get("connection"), "close")
        # The server is still fine.
        self.assertEqual(self.srv.get("/livez").status, 200)

    def test_unknown_route_and_method(self):
        self.problem(self.srv.get("/v2/precode"), 404, "not_found")
        r = self.srv.get("/v1/precode")
        self.problem(r, 405, "method_not_allowed")
        self.assertEqual(r.headers["allow"], "POST")
        r = self.srv.post("/v1/policies", {})
        self.problem(r, 405, "method_not_allowed")
        self.assertEqual(r.headers["allow"], "GET, HEAD")
        r = self.srv.raw(b"GARBAGE\r\n\r\n", check=False)
        self.assertEqual(r.status, 400)

    # ---- concurrency ---------------------------------------------------------------------
    def test_concurrent_precode_equals_serial(self):
        reqs = []
        for seed in (0, 3):
            r = copy.deepcopy(SMALL)
            r["channel_seed"] = seed
            reqs.append(r)
        reqs.append({**SMALL, "options": {"method": "direct"}})
        serial = [without_timing(self.srv.post("/v1/precode", r).json()) for r in reqs]
        n = 2 * len(reqs)
        with cf.ThreadPoolExecutor(n) as ex:
            futs = [ex.submit(self.srv.post, "/v1/precode", reqs[i % len(reqs)]) for i in range(n)]
            results = [f.result() for f in futs]
        for i, r in enumerate(results):
            self.assertEqual(r.status, 200, r.body)
            self.assertEqual(without_timing(r.json()), serial[i % len(reqs)])


class OverloadTest(unittest.TestCase):
    """More concurrent solves than workers + queue: the excess gets 503 + Retry-After quickly,
    the admitted ones succeed, health and metrics stay responsive."""

    def test_overload(self):
        # The queued request may wait min(max-queue-wait, deadline / 2) = 30 s for the running
        # one: a heavy S2DC under the sanitizers takes more than the 5 s of the default deadline.
        srv = Server("--solver-workers", "1", "--solver-queue", "1", "--http-threads", "16",
                     "--max-queue-wait-ms", "60000", "--max-deadline-ms", "60000",
                     "--no-access-log")
        try:
            heavy = copy.deepcopy(SMALL)  # about a second of S2DC in release
            heavy["channel_seed"] = 0
            results = []
            lock = threading.Lock()

            def one():
                t0 = time.time()
                r = srv.post("/v1/precode", heavy, timeout=60)
                with lock:
                    results.append((r, time.time() - t0))

            threads = [threading.Thread(target=one) for _ in range(8)]
            for t in threads:
                t.start()
                time.sleep(0.02)
            probe_worst = 0.0
            while any(t.is_alive() for t in threads):
                for path in ["/livez", "/metrics"]:
                    t0 = time.time()
                    self.assertEqual(srv.get(path).status, 200)
                    probe_worst = max(probe_worst, time.time() - t0)
                time.sleep(0.05)
            for t in threads:
                t.join()
            ok = [r for r, _ in results if r.status == 200]
            rejected = [(r, dt) for r, dt in results if r.status == 503]
            self.assertEqual(len(ok) + len(rejected), 8, [r.status for r, _ in results])
            self.assertGreaterEqual(len(ok), 2)  # the running one and the queued one
            self.assertGreaterEqual(len(rejected), 5)
            for r, dt in rejected:
                self.assertEqual(r.json()["code"], "solver_saturated")
                self.assertGreaterEqual(int(r.headers["retry-after"]), 1)
                self.assertLess(dt, 0.5)  # refused at once, not queued (target: 50 ms)
            self.assertLess(probe_worst, 0.1)
            m = srv.get("/metrics").body.decode()
            self.assertIn('hetuav_rejections_total{reason="solver_queue_full"}', m)
        finally:
            self.assertEqual(srv.stop(), 0)


class LifecycleTest(unittest.TestCase):
    def test_sigterm_drains_in_flight(self):
        srv = Server("--drain-grace-ms", "300")
        try:
            heavy = scenario_request("paper-4uav", options={"deadline_ms": 1500})
            box = {}
            t = threading.Thread(target=lambda: box.setdefault("r", srv.post("/v1/precode", heavy)))
            t.start()
            time.sleep(0.3)
            srv.signal(signal.SIGTERM)
            time.sleep(0.1)
            self.assertEqual(srv.get("/readyz").status, 503)  # readiness fails during the drain
            self.assertEqual(srv.get("/livez").status, 200)
            t.join()
            self.assertEqual(box["r"].status, 200)
            self.assertEqual(srv.proc.wait(timeout=30), 0)
        finally:
            srv.stop()

    def test_drain_timeout_ends_the_process_with_a_solve_in_flight(self):
        # A solve that outlasts --drain-timeout-s must not keep the process alive after it
        # (the drain gave up on it, so the process exits 0 at once).
        srv = Server("--drain-grace-ms", "0", "--drain-timeout-s", "1")
        try:
            import random
            rng = random.Random(1)
            ents = lambda n, z: [{"position_m": [rng.uniform(0, 400), rng.uniform(0, 400), z]}
                                 for _ in range(n)]
            body = {"uavs": [dict(u, coverage_m=80, capacity=32) for u in ents(16, 100)],
                    "gts": ents(512, 0), "eves": ents(64, 0), "channel_seed": 1,
                    "options": {"method": "s2dc", "deadline_ms": 10000}}
            t = threading.Thread(target=lambda: srv.post("/v1/precode", body, check=False, timeout=30),
                                 daemon=True)
            t.start()
            time.sleep(1.5)
            self.assertIsNone(srv.proc.poll())
            t0 = time.monotonic()
            srv.signal(signal.SIGTERM)
            self.assertEqual(srv.proc.wait(timeout=30), 0)
            self.assertLess(time.monotonic() - t0, 4.0)
            self.assertIn("drain timeout with 1 requests in flight", srv.read_log())
        finally:
            srv.stop()

    def test_sigterm_under_load_drops_no_admitted_request(self):
        """Plan traffic on 8 connections and S2DC solves in flight when SIGTERM arrives. Every
        request the server admitted is answered and reaches its client: the server's access log
        (written once a response is sent) and the clients agree on the 200s, nothing is left in
        flight, exit 0. Requests after the drain started are refused at connect, or reset
        before any response byte when they sat in the accept backlog (never admitted)."""
        import http.client
        srv = Server("--drain-grace-ms", "300")
        stop = threading.Event()
        results = []
        lock = threading.Lock()

        def traffic(kind):
            while not stop.is_set():
                body = plan_request() if kind == "plan" else {**SMALL, "options": {"deadline_ms": 800}}
                try:
                    r = srv.post("/v1/plan" if kind == "plan" else "/v1/precode", body, timeout=30)
                    out = r.status
                except ConnectionRefusedError:
                    out = "refused"  # listener closed: the request was never admitted
                except (ConnectionResetError, http.client.RemoteDisconnected, BrokenPipeError):
                    out = "reset"  # no response byte: checked against the server's log below
                except OSError as e:
                    out = f"{type(e).__name__}: {e}"
                with lock:
                    results.append(out)
                if out in ("refused", "reset"):
                    return

        workers = [threading.Thread(target=traffic, args=("plan",)) for _ in range(8)]
        workers += [threading.Thread(target=traffic, args=("precode",)) for _ in range(2)]
        try:
            for w in workers:
                w.start()
            # SIGTERM once the traffic is established (21 answers; at most 30 s), not after a fixed
            # second: under the sanitizers on a loaded 2-core machine, with S2DC solves on both
            # cores, a second held 20.
            until = time.monotonic() + 30.0
            while time.monotonic() < until:
                with lock:
                    if results.count(200) > 20:
                        break
                time.sleep(0.05)
            srv.signal(signal.SIGTERM)
            self.assertEqual(srv.proc.wait(timeout=60), 0)
            stop.set()
            for w in workers:
                w.join(timeout=60)
            log = srv.read_log()
            self.assertNotIn("drain timeout", log)
            served = len(re.findall(r"path=/v1/(?:plan|precode) status=200", log))
            answered = results.count(200)
            self.assertGreater(answered, 20)
            self.assertEqual(served, answered, "a response the server sent never reached its client")
            self.assertEqual([r for r in results if r not in (200, 503, "refused", "reset")], [])
        finally:
            stop.set()
            srv.stop()

    def test_sighup_reload(self):
        tmp = tempfile.mkdtemp(prefix="hetuav-pol-")
        for f in os.listdir(POLICY_DIR):
            if f.startswith("testpol."):
                shutil.copy(os.path.join(POLICY_DIR, f), tmp)
        srv = Server(policies=tmp)
        try:
            def names():
                return [p["name"] for p in srv.get("/v1/policies").json()["policies"]]

            self.assertEqual(names(), ["testpol"])
            # A second valid policy (same files under another name) appears after SIGHUP,
            # while plan traffic keeps flowing without a failure.
            for ext in ("json", "safetensors"):
                shutil.copy(os.path.join(tmp, "testpol." + ext), os.path.join(tmp, "copy." + ext))
            with open(os.path.join(tmp, "copy.json"), encoding="utf-8") as f:
                m = json.load(f)
            m["name"] = "copy"
            with open(os.path.join(tmp, "copy.json"), "w", encoding="utf-8") as f:
                json.dump(m, f)
            stop = threading.Event()
            failures = []

            def traffic():
                while not stop.is_set():
                    r = srv.post("/v1/plan", plan_request())
                    if r.status != 200:
                        failures.append(r.status)

            th = threading.Thread(target=traffic)
            th.start()
            time.sleep(0.2)
            srv.signal(signal.SIGHUP)
            end = time.time() + 10
            while "copy" not in names() and time.time() < end:
                time.sleep(0.05)
            self.assertEqual(sorted(names()), ["copy", "testpol"])
            # A corrupt file: the reload is refused and the old set keeps serving.
            with open(os.path.join(tmp, "copy.safetensors"), "r+b") as f:
                f.seek(200)
                f.write(b"\x00\x01\x02\x03" * 16)
            srv.signal(signal.SIGHUP)
            end = time.time() + 10
            while 'hetuav_policy_reloads_total{result="refused"} 1' not in srv.get("/metrics").body.decode():
                self.assertLess(time.time(), end, "reload refusal not reported")
                time.sleep(0.05)
            self.assertEqual(sorted(names()), ["copy", "testpol"])
            self.assertEqual(srv.post("/v1/plan", plan_request(policy="copy")).status, 200)
            # The directory gone: refused too (not an empty set).
            moved = tmp + ".moved"
            os.rename(tmp, moved)
            srv.signal(signal.SIGHUP)
            end = time.time() + 10
            while 'hetuav_policy_reloads_total{result="refused"} 2' not in srv.get("/metrics").body.decode():
                self.assertLess(time.time(), end, "reload of a missing directory not refused")
                time.sleep(0.05)
            os.rename(moved, tmp)
            self.assertEqual(sorted(names()), ["copy", "testpol"])
            stop.set()
            th.join()
            self.assertEqual(failures, [])
        finally:
            self.assertEqual(srv.stop(), 0)
            shutil.rmtree(tmp, ignore_errors=True)

    def test_second_instance_cannot_share_the_port(self):
        srv = Server()
        try:
            import subprocess
            p = subprocess.run([os.environ.get("HETUAV_SERVER_BIN", "build/bin/hetuav-server"),
                                "--port", str(srv.port)], capture_output=True, timeout=20)
            self.assertEqual(p.returncode, 1)
            self.assertIn(b"cannot bind", p.stderr)
        finally:
            srv.stop()

    def test_bad_config_is_refused(self):
        import subprocess
        p = subprocess.run([os.environ.get("HETUAV_SERVER_BIN", "build/bin/hetuav-server"),
                            "--solver-queue", "100", "--max-connections", "8", "--http-threads", "4"], capture_output=True, timeout=20)
        self.assertEqual(p.returncode, 1)
        self.assertIn(b"max_connections must be at least solver_workers + solver_queue + 2", p.stderr)
        bad_flags = [(["--header-timeout-s", "0"], b"header_timeout_s must be in [0.1, 3600]"),
                     (["--min-body-rate", "0"], b"min_body_rate must be at least 1 byte/s"),
                     (["--http-threads", "64", "--max-connections", "32"],
                      b"http_threads must not exceed max_connections"),
                     (["--tls-cert", "/nonexistent.pem"], b"tls_cert and tls_key go together"),
                     (["--tls-cert", "/nonexistent.pem", "--tls-key", "/nonexistent.key"],
                      b"cannot use the TLS certificate"),
                     (["--api-keys-file", "/nonexistent/keys"], b"cannot read the API keys file")]
        for flags, message in bad_flags:
            p = subprocess.run([os.environ.get("HETUAV_SERVER_BIN", "build/bin/hetuav-server"),
                                "--port", "0", *flags], capture_output=True, timeout=20)
            self.assertEqual(p.returncode, 1, (flags, p.stderr))
            self.assertIn(message, p.stderr, flags)
        for bad in ("0", "65"):
            p = subprocess.run([os.environ.get("HETUAV_SERVER_BIN", "build/bin/hetuav-server"),
                                "--inference-threads", bad], capture_output=True, timeout=20)
            self.assertEqual(p.returncode, 1)
            self.assertIn(b"inference_threads must be in [1, 64]", p.stderr)


class DeployTest(unittest.TestCase):
    """The shipped deployment files name only variables the server reads."""

    def test_every_variable_of_the_manifests_is_a_server_flag(self):
        import subprocess
        root = os.path.dirname(os.path.abspath(os.environ.get("HETUAV_README", "../../README.md")))
        exe = os.environ.get("HETUAV_SERVER_BIN", "build/bin/hetuav-server")
        known = set(re.findall(r"Env:(HETUAV_[A-Z_]+)", subprocess.run(
            [exe, "--help"], capture_output=True, text=True, timeout=20).stdout))
        self.assertIn("HETUAV_ADMIN_PORT", known)
        for rel in ["deploy/k8s/deployment.yaml", "Dockerfile"]:
            with open(os.path.join(root, rel), encoding="utf-8") as f:
                text = f.read()
            # Build-time CMake options (-DHETUAV_...) are not the server's.
            named = set(re.findall(r"(?<![-\w])(HETUAV_[A-Z_]+)", text)) - {
                n for n in re.findall(r"-D(HETUAV_[A-Z_]+)", text)}
            with self.subTest(file=rel):
                self.assertTrue(named)
                self.assertEqual(named - known, set())


class RunScriptTest(unittest.TestCase):
    """scripts/run sets its defaults (host, port, the demo policies) only where the caller gave
    none: the caller's flags and HETUAV_* variables win (the script runs the built server,
    HETUAV_SERVER_BIN, instead of building one)."""

    ROOT = os.path.dirname(os.path.abspath(os.environ.get("HETUAV_README", "../../README.md")))

    def run_script(self, *args, env=None, port):
        env = {"HETUAV_SERVER_BIN": os.environ.get("HETUAV_SERVER_BIN", "build/bin/hetuav-server"),
               "HETUAV_SCENARIOS_DIR": SCENARIOS_DIR, **(env or {})}
        return Server.from_command([os.path.join(self.ROOT, "scripts", "run"), *args], port, env=env)

    def assert_serves_the_test_policy(self, srv):
        names = [p["name"] for p in srv.get("/v1/policies").json()["policies"]]
        self.assertEqual(names, ["testpol"])
        self.assertEqual(srv.stop(), 0)

    def test_flags_override_the_defaults(self):
        port = free_port()
        srv = self.run_script("--port", str(port), "--policies", POLICY_DIR, port=port)
        self.assert_serves_the_test_policy(srv)

    def test_variables_override_the_defaults(self):
        port = free_port()
        srv = self.run_script(env={"HETUAV_PORT": str(port), "HETUAV_POLICIES_DIR": POLICY_DIR}, port=port)
        self.assert_serves_the_test_policy(srv)

    def test_a_flag_beats_its_variable(self):
        port, other = free_port(), free_port()
        srv = self.run_script("--port", str(port), "--policies=" + POLICY_DIR,
                              env={"HETUAV_PORT": str(other)}, port=port)
        with self.assertRaises(OSError):
            socket.create_connection(("127.0.0.1", other), timeout=1).close()
        self.assert_serves_the_test_policy(srv)


NGINX = "/usr/sbin/nginx"


def start_nginx(*backends):
    """The shipped deploy/nginx config with its upstream ports replaced by `backends` (one or
    two Servers). Returns (port, process, prefix directory)."""
    deploy = os.path.join(os.path.dirname(os.path.abspath(os.environ.get("HETUAV_README", "../../README.md"))),
                          "deploy", "nginx")
    prefix = tempfile.mkdtemp(prefix="hetuav-nginx-")
    os.chmod(prefix, 0o755)
    port = free_port()
    with open(os.path.join(deploy, "hetuav.conf"), encoding="utf-8") as f:
        conf = f.read()
    ports = [b.port for b in backends]
    conf = conf.replace("127.0.0.1:8081", f"127.0.0.1:{ports[0]}")
    if len(ports) > 1:
        conf = conf.replace("127.0.0.1:8082", f"127.0.0.1:{ports[1]}")
    else:
        conf = re.sub(r"\n\s*server 127\.0\.0\.1:8082[^\n]*", "", conf)
    conf = re.sub(r"listen 127\.0\.0\.1:8080;", f"listen 127.0.0.1:{port};", conf)
    with open(os.path.join(prefix, "hetuav.conf"), "w", encoding="utf-8") as f:
        f.write(conf)
    shutil.copy(os.path.join(deploy, "nginx.conf"), prefix)
    os.makedirs(os.path.join(prefix, "tmp"), mode=0o777)
    os.chmod(os.path.join(prefix, "tmp"), 0o777)
    proc = subprocess.Popen([NGINX, "-p", prefix, "-c", os.path.join(prefix, "nginx.conf"),
                             "-g", "daemon off;"], stderr=subprocess.PIPE)
    return port, proc, prefix


class NginxTest(unittest.TestCase):
    """Two replicas behind deploy/nginx (the shipped config, ports substituted): both serve;
    one is killed mid-run and the other keeps answering with no failed request."""

    def test_two_replicas_one_killed(self):
        if not os.path.exists(NGINX):
            self.skipTest("nginx is not installed (scripts/setup installs nginx-light)")
        a, b = Server("--no-access-log"), Server("--no-access-log")
        port, proc, prefix = start_nginx(a, b)
        try:
            front = a.through(port, proc, "nginx")
            statuses = []
            stop = threading.Event()

            def traffic():
                while not stop.is_set():
                    try:
                        statuses.append(front.post("/v1/plan", plan_request()).status)
                    except OSError as e:
                        statuses.append(str(e))

            workers = [threading.Thread(target=traffic) for _ in range(4)]
            for w in workers:
                w.start()
            time.sleep(1.0)

            def plans(srv):
                m = srv.get("/metrics").body.decode()
                hit = re.search(r'hetuav_http_requests_total\{route="/v1/plan",code="200"\} (\d+)', m)
                return int(hit.group(1)) if hit else 0

            before_a, before_b = plans(a), plans(b)
            a.proc.kill()  # SIGKILL: no drain
            a.proc.wait()
            n_at_kill = len(statuses)
            # Traffic must go on through the survivor: wait for 21+ answers after the kill (not
            # a fixed window: under the sanitizers on a loaded machine 1.5 s gave 17).
            deadline = time.time() + 20.0
            while len(statuses) - n_at_kill <= 20 and time.time() < deadline:
                time.sleep(0.05)
            stop.set()
            for w in workers:
                w.join()
            after = statuses[n_at_kill:]
            self.assertGreater(before_a, 0)
            self.assertGreater(before_b, 0)
            self.assertGreater(len(after), 20)
            self.assertEqual([s for s in statuses if s != 200], [])
            self.assertGreater(plans(b), before_b + len(after) // 2)
            self.assertEqual(front.post("/v1/precode", {**SMALL, "options": {"method": "mrt"}}).status, 200)
        finally:
            proc.terminate()
            proc.wait(timeout=10)
            a.stop()
            self.assertEqual(b.stop(), 0)
            shutil.rmtree(prefix, ignore_errors=True)


class SolverFaultTest(unittest.TestCase):
    """Degenerate inputs give a documented status with finite numbers, never a 5xx or a NaN:
    all channels zero, channels at 1e-30 and at 1e+3, an Eve with a GT's exact channels, a UAV
    with no GT, for every method."""

    @staticmethod
    def channels(gt, eve):
        return {"gt": [[[[gt(k, i, m), 0.0] for m in range(2)] for i in range(3)] for k in range(2)],
                "eve": [[[[eve(k, m), 0.0] for m in range(2)]] for k in range(2)]}

    def check(self, srv, body):
        import math

        def finite(x):
            if isinstance(x, float):
                return math.isfinite(x)
            if isinstance(x, list):
                return all(finite(v) for v in x)
            if isinstance(x, dict):
                return all(finite(v) for v in x.values())
            return True

        r = srv.post("/v1/precode", body)
        self.assertEqual(r.status, 200, r.body[:300])
        self.assertNotIn(b"null,", r.body.replace(b'"uav":null', b""))
        j = r.json()
        self.assertTrue(finite(j), j)
        self.assertGreaterEqual(j["objective_bps_hz"], 0.0)
        for u in j["uavs"]:
            self.assertLessEqual(u["power_w"], 35.0 * (1 + 1e-6))
        return j

    def test_degenerate_channels_and_geometry(self):
        srv = Server("--no-access-log", "--max-deadline-ms", "60000")
        try:
            base = {**SMALL, "assignment": [[0, 1], [2]]}
            del base["channel_seed"]
            cases = {
                "zero": self.channels(lambda k, i, m: 0.0, lambda k, m: 0.0),
                "1e-30": self.channels(lambda k, i, m: 1e-30 * (1 + i + m), lambda k, m: 1e-30),
                "1e+3": self.channels(lambda k, i, m: 1e3 * (1 + i - m), lambda k, m: 1e3),
                "eve-is-gt0": self.channels(lambda k, i, m: 1e-6 * (1 + i + m * (k + 1)),
                                            lambda k, m: 1e-6 * (1 + m * (k + 1))),
            }
            for name, ch in cases.items():
                for method in ["s2dc", "mrt", "zf", "direct"]:
                    with self.subTest(case=name, method=method):
                        j = self.check(srv, {**base, "channels": ch, "options": {"method": method}})
                        if name in ("zero", "1e-30"):
                            self.assertEqual(j["objective_bps_hz"], 0.0)
            # A UAV that serves nobody is silent and the rest is solved.
            lonely = {**SMALL, "uavs": SMALL["uavs"] + [{"position_m": [350, 350, 100], "coverage_m": 30,
                                                          "capacity": 3}]}
            j = self.check(srv, lonely)
            self.assertEqual(j["uavs"][2]["served_gts"], [])
            self.assertEqual(j["uavs"][2]["power_w"], 0.0)
            self.assertGreater(j["objective_bps_hz"], 0.0)
        finally:
            self.assertEqual(srv.stop(), 0)


class ContractProxyTest(unittest.TestCase):
    """Valid traffic on every route through Prism's validating proxy built from openapi.yaml
    (`prism proxy --errors`): any request or response that breaks the contract is an error."""

    def test_traffic_through_prism(self):
        import re
        import subprocess
        root = os.path.dirname(os.path.abspath(os.environ.get("HETUAV_README", "../../README.md")))
        prism = os.path.join(root, "tools", "npm", "node_modules", ".bin", "prism")
        self.assertTrue(os.path.exists(prism),
                        f"{prism} is missing: scripts/setup installs it (npm ci in tools/npm)")
        srv = Server("--no-access-log")
        port = free_port()
        log = open(os.path.join(srv.dir, "prism.log"), "w+")
        proc = subprocess.Popen([prism, "proxy", os.environ.get("HETUAV_OPENAPI", "../../openapi.yaml"),
                                 f"http://127.0.0.1:{srv.port}", "--errors", "-h", "127.0.0.1", "-p", str(port)],
                                stdout=log, stderr=subprocess.STDOUT)
        try:
            front = srv.through(port, proc, "prism", timeout=60, check=False, final_newline=False)
            pre = front.post("/v1/precode", SMALL)
            calls = [
                ("GET", "/livez", None), ("GET", "/readyz", None), ("GET", "/metrics", None),
                ("GET", "/v1/policies", None), ("GET", "/v1/scenarios", None),
                ("GET", "/v1/scenarios/paper-4uav", None),
                ("POST", "/v1/precode", GIVEN), ("POST", "/v1/precode", {**SMALL, "options": {"method": "zf"}}),
                ("POST", "/v1/precode", {**SMALL, "options": {"method": "mrt"}}),
                ("POST", "/v1/evaluate", {**SMALL, "precoders": [{"common": u["common"], "private": u["private"]}
                                                                 for u in pre.json()["uavs"]]}),
                ("POST", "/v1/plan", plan_request()), ("POST", "/v1/plan", plan_request(mode="sample", seed=3)),
            ]
            self.assertEqual(pre.status, 200, pre.body)
            for method, path, body in calls:
                with self.subTest(f"{method} {path}"):
                    r = front.request(method, path, body)
                    self.assertEqual(r.status, 200, r.body[:500])
            log.flush()
            log.seek(0)
            text = log.read()
            self.assertNotRegex(text, r"(?i)violation|✖|error ", text[-3000:])
        finally:
            proc.terminate()
            proc.wait(timeout=10)
            self.assertEqual(srv.stop(), 0)


class DocsTest(unittest.TestCase):
    """The README's curl examples run against a live server and answer what they say."""

    def test_readme_curl_examples(self):
        import subprocess
        import sys
        readme = os.environ.get("HETUAV_README", "../../README.md")
        root = os.path.dirname(os.path.abspath(readme))
        sys.path.insert(0, os.path.join(root, "scripts", "py"))
        import readme_examples
        examples = readme_examples.examples(readme)
        self.assertGreaterEqual(len(examples), 9)
        tmp = tempfile.mkdtemp(prefix="hetuav-demo-")
        make = os.path.join(root, "scripts", "py", "make_policy.py")
        subprocess.run(["/usr/bin/python3", make, tmp, "demo-random", "--seed", "7", "--agents", "1",
                        "--uavs", "4"], check=True, capture_output=True)
        srv = Server(policies=tmp)
        try:
            seen = set()
            for cmd, expected in examples:
                url = re.search(r"http://127\.0\.0\.1:\d+(\S*)", cmd).group(1)
                method = "POST" if "-X POST" in cmd else "GET"
                seen.add(url)
                with self.subTest(cmd=cmd[:80]):
                    rc, status, ctype, body, err = readme_examples.run(cmd, f"http://127.0.0.1:{srv.port}")
                    self.assertEqual(rc, 0, err)
                    self.assertEqual(status, expected, body[:300])
                    CONTRACT.check_response(method, url, status, ctype, body)
                    if status == 200 and ctype.startswith("application/json"):
                        # An example shows an answer worth having: a feasible evaluation.
                        self.assertNotEqual(json.loads(body).get("feasible"), False, body[:300])
            for route in ["/livez", "/readyz", "/metrics", "/v1/precode", "/v1/plan", "/v1/evaluate",
                          "/v1/policies"]:
                self.assertIn(route, seen)
        finally:
            self.assertEqual(srv.stop(), 0)
            shutil.rmtree(tmp, ignore_errors=True)


def request_examples():
    """(method, path, example name, request schema, example value) of every request example in
    openapi.yaml."""
    for path, item in CONTRACT.doc["paths"].items():
        for method, op in item.items():
            if not isinstance(op, dict) or "requestBody" not in op:
                continue
            content = op["requestBody"]["content"]["application/json"]
            for name, ex in content.get("examples", {}).items():
                yield method, path, name, content["schema"], ex["value"]


class ExamplesTest(unittest.TestCase):
    def test_openapi_request_examples_are_answered(self):
        # Each request example of openapi.yaml, sent to a server with the shipped policies,
        # gets its 200 (schema-valid examples the server refused went unnoticed before).
        repo = os.path.dirname(os.path.abspath(os.environ.get("HETUAV_README", "../../README.md")))
        srv = Server(policies=os.path.join(repo, "policies"))
        try:
            n = 0
            for method, path, name, _, value in request_examples():
                with self.subTest(example=f"{method} {path} {name}"):
                    r = srv.request(method.upper(), path, value)  # checks the schema
                    self.assertEqual(r.status, 200, r.body[:300])
                    n += 1
            self.assertGreaterEqual(n, 3)
        finally:
            self.assertEqual(srv.stop(), 0)


class ContractTest(unittest.TestCase):
    def test_openapi_document(self):
        doc = CONTRACT.doc
        self.assertTrue(doc["openapi"].startswith("3.1"))
        import jsonschema
        cls = jsonschema.validators.validator_for({"$schema": "https://json-schema.org/draft/2020-12/schema"})
        for name, schema in doc["components"]["schemas"].items():
            with self.subTest(schema=name):
                cls.check_schema(schema)
        # Every route of docs/api.md is described, every $ref resolves, every example validates.
        for path in ["/v1/precode", "/v1/plan", "/v1/evaluate", "/v1/policies", "/livez", "/readyz", "/metrics"]:
            self.assertIn(path, doc["paths"])
        text = json.dumps(doc)
        import re
        for ref in set(re.findall(r'"\$ref": "#/([^"]+)"', text)):
            node = doc
            for part in ref.split("/"):
                self.assertIn(part, node, ref)
                node = node[part]
        for method, path, name, schema, value in request_examples():
            with self.subTest(example=f"{method} {path} {name}"):
                CONTRACT.validate(schema, value)

    def test_contract_rejects_a_wrong_response(self):
        # The checker itself must be able to fail.
        with self.assertRaises(Exception):
            CONTRACT.check_response("GET", "/livez", 200, "application/json", b'{"status": 1}\n')
        with self.assertRaises(Exception):
            CONTRACT.check_response("POST", "/v1/plan", 200, "application/json", b'{"policy": "x"}\n')
        with self.assertRaises(AssertionError):
            CONTRACT.check_response("GET", "/livez", 418, "application/json", b'{}\n')
        with self.assertRaisesRegex(AssertionError, "newline"):
            CONTRACT.check_response("GET", "/livez", 200, "application/json", b'{"status": "ok"}')
        CONTRACT.check_response("GET", "/livez", 200, "application/json", b'{"status": "ok"}\n')

    NPM = os.path.join(os.path.dirname(os.path.abspath(os.environ.get("HETUAV_README", "../../README.md"))),
                       "tools", "npm")
    REDOCLY = ["--config", os.path.join(NPM, "redocly.yaml")]
    SPECTRAL = ["--ruleset", os.path.join(NPM, "spectral.yaml"), "--fail-severity", "warn"]

    def lint(self, tool, args, document=None):
        """`<tool> lint <args> <document>` with tools/npm's pinned linter."""
        import subprocess
        exe = os.path.join(self.NPM, "node_modules", ".bin", tool)
        self.assertTrue(os.path.exists(exe),
                        f"{exe} is missing: scripts/setup installs it (npm ci in tools/npm)")
        doc = document or os.environ.get("HETUAV_OPENAPI", "../../openapi.yaml")
        env = {**os.environ, "REDOCLY_SUPPRESS_UPDATE_NOTICE": "true", "REDOCLY_TELEMETRY": "off"}
        return subprocess.run([exe, "lint", *args, doc], capture_output=True, text=True,
                              timeout=120, env=env)

    def test_openapi_passes_redocly_and_spectral(self):
        # Redocly's recommended rules and Spectral's spectral:oas, warnings included: both
        # must report nothing.
        redocly = self.lint("redocly", self.REDOCLY + ["--format", "stylish"])
        self.assertEqual(redocly.returncode, 0, redocly.stdout + redocly.stderr)
        self.assertNotIn("warning", redocly.stdout + redocly.stderr)
        spectral = self.lint("spectral", self.SPECTRAL)
        self.assertEqual(spectral.returncode, 0, spectral.stdout + spectral.stderr)

    def test_the_linters_can_fail(self):
        bad = os.path.join(tempfile.mkdtemp(prefix="hetuav-lint-"), "openapi.yaml")
        with open(os.environ.get("HETUAV_OPENAPI", "../../openapi.yaml"), encoding="utf-8") as f:
            text = f.read()
        with open(bad, "w", encoding="utf-8") as f:  # an operation without tags or description
            f.write(text.replace("      tags: [scenarios]\n", "", 1))
        self.assertNotEqual(self.lint("spectral", self.SPECTRAL, document=bad).returncode, 0)
        with open(bad, "w", encoding="utf-8") as f:  # an operation with no security declared
            f.write(text.replace("security:\n  - bearerAuth: []\n  - {}\n", "", 1))
        self.assertNotEqual(self.lint("redocly", self.REDOCLY, document=bad).returncode, 0)


if __name__ == "__main__":
    unittest.main()
