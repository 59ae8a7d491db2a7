"""Black-box harness for hetuav-server: starts the real binary on an ephemeral port, sends
requests (http.client or raw sockets) and checks every response against openapi.yaml."""
import copy
import http.client
import json
import os
import re
import signal
import socket
import subprocess
import tempfile
import time

import jsonschema
import yaml

SERVER_BIN = os.environ.get("HETUAV_SERVER_BIN", "build/bin/hetuav-server")
OPENAPI = os.environ.get("HETUAV_OPENAPI", "openapi.yaml")
POLICY_DIR = os.environ.get("HETUAV_TEST_POLICY_DIR", "build/test-policies")
SCENARIOS_DIR = os.environ.get("HETUAV_SCENARIOS_DIR", "scenarios")


class Contract:
    """openapi.yaml as JSON Schema 2020-12 (OpenAPI 3.1): checks responses and examples."""

    def __init__(self, path=OPENAPI):
        with open(path, encoding="utf-8") as f:
            self.doc = yaml.safe_load(f)
        self.resolver = jsonschema.RefResolver.from_schema(self.doc)
        self.paths = []
        for template, item in self.doc["paths"].items():
            rx = "^" + re.sub(r"\{[^/]+\}", "[^/]+", template) + "$"
            self.paths.append((re.compile(rx), template, item))
        self.violations = []

    def validate(self, schema, instance):
        cls = jsonschema.validators.validator_for({"$schema": "https://json-schema.org/draft/2020-12/schema"})
        cls(schema, resolver=self.resolver).validate(instance)

    def operation(self, method, path):
        for rx, template, item in self.paths:
            if rx.match(path):
                return template, item.get(method.lower())
        return None, None

    def check_response(self, method, path, status, content_type, body, final_newline=True):
        """Raises AssertionError when the response is not what openapi.yaml documents (and, with
        final_newline, when a JSON body does not end with a newline: hetuav-server's own, not a
        proxy's that re-serialises it)."""
        template, op = self.operation(method, path.split("?")[0])
        if op is None:
            # Unknown routes and methods answer problem+json with 404/405.
            assert status in (404, 405), f"{method} {path}: undocumented route gave {status}"
            assert content_type == "application/problem+json", content_type
            assert not final_newline or body.endswith(b"\n"), f"{method} {path}: no final newline"
            self.validate({"$ref": "#/components/schemas/Problem"}, json.loads(body))
            return
        responses = op["responses"]
        resp = responses.get(str(status)) or responses.get("default")
        assert resp is not None, f"{method} {template}: status {status} is not documented"
        if "$ref" in resp:
            name = resp["$ref"].split("/")[-1]
            resp = self.doc["components"]["responses"][name]
        content = resp.get("content", {})
        base = (content_type or "").split(";")[0].strip()
        assert base in content, f"{method} {template} {status}: content type {content_type!r} not documented"
        if base.endswith("json"):
            # A JSON body ends with a newline, so that a shell prompt after curl starts a line.
            assert not final_newline or body.endswith(b"\n"), \
                f"{method} {template} {status}: body does not end with a newline"
            self.validate(content[base]["schema"], json.loads(body))


CONTRACT = Contract()


class Response:
    def __init__(self, status, headers, body):
        self.status = status
        self.headers = {k.lower(): v for k, v in headers}
        self.body = body

    def json(self):
        return json.loads(self.body)

    @property
    def content_type(self):
        return self.headers.get("content-type", "")


def free_port():
    """A loopback port nobody listens on now (bound, then released)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Server:
    """The real binary on an ephemeral port; stopped with SIGTERM (exit code kept)."""

    final_newline = True  # hetuav-server ends every JSON body with one

    tls = None  # an ssl.SSLContext when the server serves https

    def __init__(self, *extra, policies=POLICY_DIR, env=None, tls=None):
        self.tls = tls
        self.dir = tempfile.mkdtemp(prefix="hetuav-svc-")
        port_file = os.path.join(self.dir, "port")
        self.log_path = os.path.join(self.dir, "server.log")
        self.log = open(self.log_path, "wb")
        args = [SERVER_BIN, "--port", "0", "--port-file", port_file, "--policies", policies,
                "--scenarios", SCENARIOS_DIR, *extra]
        self.proc = subprocess.Popen(args, stdout=self.log, stderr=subprocess.STDOUT,
                                     env={**os.environ, **(env or {})})
        deadline = time.time() + 20
        while not os.path.exists(port_file):
            if self.proc.poll() is not None:
                raise RuntimeError(f"server exited {self.proc.returncode}: {self.read_log()}")
            if time.time() > deadline:
                raise RuntimeError("server did not start: " + self.read_log())
            time.sleep(0.02)
        with open(port_file) as f:
            self.port = int(f.read().strip())
        self.wait_ready()

    @classmethod
    def from_command(cls, command, port, env=None, timeout=20):
        """A server started by another command (scripts/run, say) that serves on `port`."""
        self = cls.__new__(cls)
        self.dir = tempfile.mkdtemp(prefix="hetuav-svc-")
        self.log_path = os.path.join(self.dir, "server.log")
        self.log = open(self.log_path, "wb")
        self.proc = subprocess.Popen(command, stdout=self.log, stderr=subprocess.STDOUT,
                                     env={**os.environ, **(env or {})})
        self.port = port
        end = time.time() + timeout
        while True:
            try:
                self.wait_ready(timeout=0.5)
                return self
            except RuntimeError:
                if self.proc.poll() is not None:
                    raise RuntimeError(f"{command[0]} exited {self.proc.returncode}: {self.read_log()}")
                if time.time() > end:
                    self.stop()
                    raise RuntimeError(f"{command[0]} did not serve on {port}: {self.read_log()}")

    def wait_ready(self, timeout=10):
        end = time.time() + timeout
        while time.time() < end:
            try:
                if self.get("/livez").status == 200:
                    return
            except OSError:
                pass
            time.sleep(0.02)
        raise RuntimeError("server not live")

    def read_log(self):
        self.log.flush()
        with open(self.log_path, "rb") as f:
            return f.read().decode("utf-8", "replace")

    def request(self, method, path, body=None, headers=None, timeout=60, check=True):
        if self.tls is not None:
            conn = http.client.HTTPSConnection("127.0.0.1", self.port, timeout=timeout,
                                               context=self.tls)
        else:
            conn = http.client.HTTPConnection("127.0.0.1", self.port, timeout=timeout)
        hdrs = dict(headers or {})
        data = body
        if isinstance(body, (dict, list)):
            data = json.dumps(body).encode()
            hdrs.setdefault("Content-Type", "application/json")
        elif isinstance(body, str):
            data = body.encode()
        try:
            conn.request(method, path, body=data, headers=hdrs)
            r = conn.getresponse()
            resp = Response(r.status, r.getheaders(), r.read())
        finally:
            conn.close()
        if check:
            CONTRACT.check_response(method, path, resp.status, resp.content_type, resp.body,
                                    final_newline=self.final_newline)
        return resp

    def get(self, path, **kw):
        return self.request("GET", path, **kw)

    def post(self, path, body, **kw):
        return self.request("POST", path, body, **kw)

    def raw(self, data, timeout=10, method="POST", path="/v1/precode", check=True):
        """Sends raw bytes, returns the first response (the server must answer and close)."""
        with socket.create_connection(("127.0.0.1", self.port), timeout=timeout) as s:
            s.sendall(data)
            buf = b""
            while True:
                try:
                    chunk = s.recv(65536)
                except socket.timeout:
                    break
                if not chunk:
                    break
                buf += chunk
                head, sep, rest = buf.partition(b"\r\n\r\n")
                if sep:
                    m = re.search(rb"(?i)content-length:\s*(\d+)", head)
                    if m and len(rest) >= int(m.group(1)):
                        break
        head, _, rest = buf.partition(b"\r\n\r\n")
        lines = head.decode("latin-1").split("\r\n")
        status = int(lines[0].split()[1])
        headers = [tuple(x.strip() for x in l.split(":", 1)) for l in lines[1:] if ":" in l]
        resp = Response(status, headers, rest)
        if check:
            CONTRACT.check_response(method, path, resp.status, resp.content_type, resp.body,
                                    final_newline=self.final_newline)
        return resp

    def through(self, port, proc, name, timeout=10, check=True, final_newline=True):
        """A view of this server through a proxy (nginx, prism) listening on `port`, once the
        proxy answers /livez; fails if the proxy process `proc` exits first. final_newline=False
        for a proxy that re-serialises JSON bodies."""
        front = copy.copy(self)
        front.port = port
        front.final_newline = final_newline
        end = time.time() + timeout
        while True:
            try:
                if front.get("/livez", check=check).status == 200:
                    return front
            except OSError:
                pass
            if proc.poll() is not None:
                raise AssertionError(f"{name} exited")
            if time.time() > end:
                raise AssertionError(f"{name} did not come up")
            time.sleep(0.05)

    def signal(self, sig):
        self.proc.send_signal(sig)

    def stop(self, timeout=30):
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self.log.close()
        return self.proc.returncode
