"""The HTTP client of hetuav-server (standard library only)."""
import http.client
import itertools
import json
import os
import random
import ssl
import threading
import time
import urllib.parse


class ApiError(Exception):
    """A problem answer of the service (RFC 9457): status, stable code, JSON pointer of the field
    at fault (or None), detail, and the request id that the server's access log shows."""

    def __init__(self, status, code, detail, pointer=None, request_id=None, body=None):
        self.status = status
        self.code = code
        self.detail = detail
        self.pointer = pointer
        self.request_id = request_id
        self.body = body
        where = f" at {pointer}" if pointer else ""
        super().__init__(f"{status} {code}{where}: {detail} (request id {request_id})")


class TransportError(Exception):
    """No answer: the connection failed, or the server did not answer within the timeout,
    after every retry the budget allowed."""


class Client:
    """hetuav-server's routes as methods; requests and responses as dicts matching openapi.yaml.

    base_url: e.g. "http://127.0.0.1:8080". timeout: seconds per attempt (a S2DC solve with the
    default deadline takes up to 10 s). retries: further attempts after a 503 (honouring its
    Retry-After, capped at max_retry_after_s) or a failed connection (jittered exponential
    backoff), all within retry_budget_s. A timeout is not retried: the server may still be
    solving the request, and sending it again would queue a second solve. request_id_prefix: each request carries X-Request-Id
    "<prefix>-<pid>-<n>". api_key: sent as `Authorization: Bearer <key>` (a server started with
    --api-keys-file needs one). https:// base URLs verify the server's certificate against
    ca_file (PEM; default: the system's CAs) or an ssl.SSLContext given as ssl_context. One
    Client may be shared by threads (a connection per thread, kept alive)."""

    def __init__(self, base_url="http://127.0.0.1:8080", timeout=30.0, retries=3,
                 retry_budget_s=60.0, max_retry_after_s=30.0, backoff_s=0.05,
                 request_id_prefix="py", api_key=None, ca_file=None, ssl_context=None):
        url = urllib.parse.urlsplit(base_url)
        if url.scheme not in ("http", "https") or not url.hostname:
            raise ValueError(f"base_url must be http(s)://host[:port], got {base_url!r}")
        if api_key is not None and (not isinstance(api_key, str) or not api_key
                                    or any(c in api_key for c in "\r\n")):
            raise ValueError("api_key must be a non-empty string without line breaks")
        self._tls = None
        if url.scheme == "https":
            self._tls = ssl_context or ssl.create_default_context(cafile=ca_file)
        elif ca_file is not None or ssl_context is not None:
            raise ValueError("ca_file and ssl_context are for https:// base URLs")
        self._auth = f"Bearer {api_key}" if api_key else None
        for name, value in (("timeout", timeout), ("retry_budget_s", retry_budget_s),
                            ("max_retry_after_s", max_retry_after_s), ("backoff_s", backoff_s)):
            if not (isinstance(value, (int, float)) and value >= 0):
                raise ValueError(f"{name} must be a number >= 0, got {value!r}")
        if not (isinstance(retries, int) and retries >= 0):
            raise ValueError(f"retries must be an integer >= 0, got {retries!r}")
        self.base_url = base_url.rstrip("/")
        self._host, self._port = url.hostname, url.port or (443 if self._tls else 80)
        self._prefix = url.path.rstrip("/")
        self.timeout = timeout
        self.retries = retries
        self.retry_budget_s = retry_budget_s
        self.max_retry_after_s = max_retry_after_s
        self.backoff_s = backoff_s
        self._ids = itertools.count(1)
        self._id_base = f"{request_id_prefix}-{os.getpid()}-"
        self._local = threading.local()
        self.stats = {"requests": 0, "retries": 0, "saturated": 0, "connection_errors": 0}
        self._stats_lock = threading.Lock()

    # ---- routes --------------------------------------------------------------------------
    def precode(self, request):
        """POST /v1/precode: precoders, rates and the solver's report for one slot."""
        return self._json("POST", "/v1/precode", request)

    def evaluate(self, request):
        """POST /v1/evaluate: rates and F of the caller's precoders."""
        return self._json("POST", "/v1/evaluate", request)

    def plan(self, request):
        """POST /v1/plan: every UAV's next action from a policy."""
        return self._json("POST", "/v1/plan", request)

    def policies(self):
        """GET /v1/policies: the list of the policies being served (their manifests)."""
        return self._json("GET", "/v1/policies")["policies"]

    def scenarios(self):
        """GET /v1/scenarios: name and entity counts of every scenario."""
        return self._json("GET", "/v1/scenarios")["scenarios"]

    def scenario(self, name):
        """GET /v1/scenarios/{name}: the whole scenario (params, uavs, gts, eves)."""
        if not isinstance(name, str) or not name or "/" in name:
            raise ValueError(f"name must be a scenario name, got {name!r}")
        return self._json("GET", "/v1/scenarios/" + urllib.parse.quote(name, safe=""))

    def livez(self):
        """True when the process answers (GET /livez)."""
        self._json("GET", "/livez")
        return True

    def readyz(self):
        """True when the server takes traffic, False while it drains (503, not retried)."""
        try:
            self._call("GET", "/readyz", None, retry=False)
            return True
        except ApiError as e:
            if e.status == 503:
                return False
            raise

    def metrics(self):
        """GET /metrics: the Prometheus exposition text."""
        return self._call("GET", "/metrics", None)[1].decode("utf-8")

    # ---- transport -------------------------------------------------------------------------
    def _json(self, method, path, body=None):
        if body is not None and not isinstance(body, dict):
            raise ValueError(f"the request must be a dict, got {type(body).__name__}")
        return json.loads(self._call(method, path, body)[1])

    def _connection(self):
        conn = getattr(self._local, "conn", None)
        if conn is None:
            if self._tls is not None:
                conn = http.client.HTTPSConnection(self._host, self._port, timeout=self.timeout,
                                                   context=self._tls)
            else:
                conn = http.client.HTTPConnection(self._host, self._port, timeout=self.timeout)
            self._local.conn = conn
        return conn

    def _drop_connection(self):
        conn = getattr(self._local, "conn", None)
        if conn is not None:
            conn.close()
        self._local.conn = None

    def _call(self, method, path, body, retry=True):
        """(status, body bytes) of a 2xx answer; raises ApiError or TransportError."""
        payload = None if body is None else json.dumps(body).encode("utf-8")
        rid = self._id_base + str(next(self._ids))
        headers = {"X-Request-Id": rid}
        if self._auth:
            headers["Authorization"] = self._auth
        if payload is not None:
            headers["Content-Type"] = "application/json"
        start = time.monotonic()
        for attempt in range(self.retries + 1 if retry else 1):
            self._count("requests")
            wait = None
            try:
                resp, data = self._exchange(method, path, payload, headers)
            except TimeoutError as e:
                self._drop_connection()
                raise TransportError(f"{method} {self.base_url}{path}: no answer within "
                                     f"{self.timeout} s ({e}; request id {rid})") from None
            except ssl.SSLCertVerificationError as e:  # no retry verifies it
                self._drop_connection()
                raise TransportError(f"{method} {self.base_url}{path}: the server's certificate "
                                     f"is not trusted ({e.verify_message}; see ca_file)") from None
            except (OSError, http.client.HTTPException) as e:
                self._drop_connection()
                self._count("connection_errors")
                error = TransportError(f"{method} {self.base_url}{path}: {e} (request id {rid})")
                wait = self.backoff_s * 2 ** attempt * random.random()
            else:
                if 200 <= resp.status < 300:
                    return resp.status, data
                error = self._problem(resp.status, data, rid)
                if resp.status == 503:
                    self._count("saturated")
                    after = _retry_after(resp.getheader("Retry-After"))
                    if after is not None and after <= self.max_retry_after_s:
                        wait = after + random.uniform(0.0, 0.1 * max(after, 0.05))
            if wait is None or not retry or attempt == self.retries:
                raise error
            if time.monotonic() - start + wait > self.retry_budget_s:
                raise error
            self._count("retries")
            time.sleep(wait)
        raise AssertionError("unreachable")

    def _exchange(self, method, path, payload, headers):
        """One request on this thread's connection. A kept-alive connection the server closed
        while it was idle fails before anything was sent: that is retried once on a new
        connection at once (it is not one of the caller's retries)."""
        reused = getattr(self._local, "conn", None) is not None
        try:
            return self._send(method, path, payload, headers)
        except (http.client.RemoteDisconnected, BrokenPipeError, ConnectionResetError):
            if not reused:
                raise
            self._drop_connection()
            return self._send(method, path, payload, headers)

    def _send(self, method, path, payload, headers):
        conn = self._connection()
        conn.request(method, self._prefix + path, body=payload, headers=headers)
        resp = conn.getresponse()
        data = resp.read()
        if resp.getheader("Connection", "").lower() == "close":
            self._drop_connection()
        return resp, data

    def _count(self, key):
        with self._stats_lock:
            self.stats[key] += 1

    @staticmethod
    def _problem(status, data, rid):
        try:
            p = json.loads(data)
        except ValueError:
            return ApiError(status, "http_error", data[:200].decode("utf-8", "replace"),
                            request_id=rid)
        return ApiError(status, p.get("code", "http_error"), p.get("detail", ""),
                        pointer=p.get("pointer"), request_id=rid, body=p)


def _retry_after(value):
    """Seconds of a Retry-After header (delta-seconds form), or None."""
    if value is None or not value.strip().isdigit():
        return None
    return float(value.strip())
