"""Authentication (bearer API keys, reloaded on SIGHUP) and TLS of hetuav-server, against the
real binary, with the Python client and the test CA of tests/tls."""
import hashlib
import http.client
import os
import re
import signal
import socket
import ssl
import sys
import tempfile
import time
import unittest

from harness import Server
from test_service import plan_request

HERE = os.path.dirname(os.path.abspath(__file__))
TLS = os.path.join(HERE, "..", "tls")
sys.path.insert(0, os.path.join(HERE, "..", "..", "python"))
from hetuav.client import ApiError, Client, TransportError  # noqa: E402

KEY_A = "hetuav-test-key-alpha-0123456789"
KEY_B = "hetuav-test-key-bravo-9876543210"


def reloads(srv, result):
    m = srv.get("/metrics").body.decode()
    hit = re.search(r'hetuav_policy_reloads_total\{result="' + result + r'"\} (\d+)', m)
    return int(hit.group(1)) if hit else 0


class AuthTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.dir = tempfile.mkdtemp(prefix="hetuav-keys-")
        cls.keys = os.path.join(cls.dir, "keys")
        cls.write_keys(KEY_A, "sha256:" + hashlib.sha256(KEY_B.encode()).hexdigest())
        cls.srv = Server("--api-keys-file", cls.keys)

    @classmethod
    def tearDownClass(cls):
        assert cls.srv.stop() == 0

    @classmethod
    def write_keys(cls, *lines):
        with open(cls.keys + ".tmp", "w", encoding="utf-8") as f:
            f.write("# test keys\n\n" + "\n".join(lines) + "\n")
        os.replace(cls.keys + ".tmp", cls.keys)

    def reload(self):
        before = reloads(self.srv, "ok") + reloads(self.srv, "refused")
        self.srv.signal(signal.SIGHUP)
        end = time.time() + 10
        while reloads(self.srv, "ok") + reloads(self.srv, "refused") == before:
            self.assertLess(time.time(), end, "the reload did not happen")
            time.sleep(0.02)

    def unauthorized(self, resp, presented):
        self.assertEqual(resp.status, 401, resp.body)
        self.assertEqual(resp.json()["code"], "unauthorized")
        want = 'Bearer realm="hetuav"' + (', error="invalid_token"' if presented else "")
        self.assertEqual(resp.headers.get("www-authenticate"), want)

    def test_no_key_or_a_wrong_key_is_refused_on_every_data_route(self):
        for method, path, body in [("POST", "/v1/plan", plan_request()),
                                   ("POST", "/v1/precode", {"uavs": []}),
                                   ("GET", "/v1/policies", None), ("GET", "/v1/scenarios", None),
                                   ("GET", "/v1/scenarios/paper-4uav", None)]:
            with self.subTest(path=path):
                self.unauthorized(self.srv.request(method, path, body), presented=False)
                for auth in ["Bearer wrong", "Bearer " + KEY_A + "x", "Basic " + KEY_A, "Bearer"]:
                    self.unauthorized(self.srv.request(method, path, body,
                                                       headers={"Authorization": auth}),
                                      presented=True)

    def test_a_right_key_is_served_and_health_is_open(self):
        for key in (KEY_A, KEY_B):  # a plain line and a sha256: line
            r = self.srv.post("/v1/plan", plan_request(), headers={"Authorization": "Bearer " + key})
            self.assertEqual(r.status, 200, r.body)
            r = self.srv.get("/v1/policies", headers={"Authorization": "bearer  " + key})
            self.assertEqual(r.status, 200)
        for path in ("/livez", "/readyz", "/metrics"):
            self.assertEqual(self.srv.get(path).status, 200, path)
        client = Client(f"http://127.0.0.1:{self.srv.port}", api_key=KEY_A, retries=0)
        self.assertEqual(client.policies()[0]["name"], "testpol")
        with self.assertRaises(ApiError) as e:
            Client(f"http://127.0.0.1:{self.srv.port}", retries=0).policies()
        self.assertEqual(e.exception.status, 401)

    def test_a_key_never_reaches_the_log(self):
        self.srv.post("/v1/plan", plan_request(), headers={"Authorization": "Bearer " + KEY_A})
        self.srv.get("/v1/policies", headers={"Authorization": "Bearer not-a-key-" + KEY_B})
        log = self.srv.read_log()
        self.assertIn("path=/v1/plan status=200", log)
        for secret in (KEY_A, KEY_B, "not-a-key"):
            self.assertNotIn(secret, log)

    def test_a_revoked_key_is_refused_after_sighup(self):
        try:
            self.write_keys(KEY_B)
            self.reload()
            self.unauthorized(self.srv.get("/v1/policies", headers={"Authorization": "Bearer " + KEY_A}),
                              presented=True)
            self.assertEqual(self.srv.get("/v1/policies",
                                          headers={"Authorization": "Bearer " + KEY_B}).status, 200)
            # A keys file that does not parse refuses the reload: the old keys keep serving.
            self.write_keys("sha256:not-hex")
            self.reload()
            self.assertEqual(self.srv.get("/v1/policies",
                                          headers={"Authorization": "Bearer " + KEY_B}).status, 200)
            self.assertGreaterEqual(reloads(self.srv, "refused"), 1)
        finally:
            self.write_keys(KEY_A, "sha256:" + hashlib.sha256(KEY_B.encode()).hexdigest())
            self.reload()


class MetricsAuthTest(unittest.TestCase):
    def test_metrics_need_a_key_with_metrics_auth(self):
        d = tempfile.mkdtemp(prefix="hetuav-keys-")
        with open(os.path.join(d, "keys"), "w", encoding="utf-8") as f:
            f.write(KEY_A + "\n")
        srv = Server("--api-keys-file", os.path.join(d, "keys"), "--metrics-auth")
        try:
            self.assertEqual(srv.get("/metrics").status, 401)
            self.assertEqual(srv.get("/metrics", headers={"Authorization": "Bearer " + KEY_A}).status, 200)
            self.assertEqual(srv.get("/livez").status, 200)
        finally:
            self.assertEqual(srv.stop(), 0)


class TlsTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.ctx = ssl.create_default_context(cafile=os.path.join(TLS, "ca.pem"))
        cls.srv = Server("--tls-cert", os.path.join(TLS, "server.pem"),
                         "--tls-key", os.path.join(TLS, "server.key"), tls=cls.ctx)

    @classmethod
    def tearDownClass(cls):
        assert cls.srv.stop() == 0

    def test_https_with_the_test_ca(self):
        self.assertEqual(self.srv.post("/v1/plan", plan_request()).status, 200)
        client = Client(f"https://127.0.0.1:{self.srv.port}", ca_file=os.path.join(TLS, "ca.pem"))
        self.assertTrue(client.livez())
        self.assertIn("actions", client.plan(plan_request()))

    def test_an_untrusted_certificate_is_refused_by_the_client(self):
        client = Client(f"https://127.0.0.1:{self.srv.port}",
                        ca_file=os.path.join(TLS, "other-ca.pem"))
        t = time.monotonic()
        with self.assertRaisesRegex(TransportError, "not trusted"):
            client.livez()
        self.assertLess(time.monotonic() - t, 2.0)  # not retried

    def test_plain_http_to_the_tls_port_fails_cleanly(self):
        t = time.monotonic()
        conn = http.client.HTTPConnection("127.0.0.1", self.srv.port, timeout=5)
        with self.assertRaises((http.client.HTTPException, ConnectionError)):
            conn.request("GET", "/livez")
            conn.getresponse().read()
        conn.close()
        self.assertLess(time.monotonic() - t, 2.0)
        # A client that stops in the middle of its handshake is closed at the header deadline
        # and holds no thread meanwhile; the server goes on serving.
        with socket.create_connection(("127.0.0.1", self.srv.port)) as s:
            s.sendall(b"\x16\x03\x01")
            self.assertEqual(self.srv.get("/livez").status, 200)
        self.assertEqual(self.srv.get("/livez").status, 200)


if __name__ == "__main__":
    unittest.main()
