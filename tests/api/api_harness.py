"""The API tests' machinery: real daemons on free loopback ports, an HTTP client that keeps
every response's status, headers and body, raw-socket requests for the misbehaving clients,
problem checks against proto/problems.json, and the optional schema check of every JSON
response against proto/openapi.yaml (through tests/api/schema.py, when it exists).

Stdlib only. Used by test_api.py; nothing here knows about a particular test.
"""
import atexit
import http.client
import json
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import urllib.parse

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
TMP = tempfile.mkdtemp(prefix="meshd-api-")


@atexit.register
def _remove_tmp():
    if not os.environ.get("MESHD_API_KEEP_TMP"):
        shutil.rmtree(TMP, ignore_errors=True)
HEX32 = re.compile(r"^[0-9a-f]{32}$")
RFC3339_MS = re.compile(r"^\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d\.\d{3}Z$")
SANITIZER_MARKS = ("ERROR: AddressSanitizer", "LeakSanitizer", "runtime error:",
                   "ThreadSanitizer", "ERROR: libFuzzer")


class Skip(Exception):
    pass


class Failure(AssertionError):
    pass


def expect(cond, what):
    if not cond:
        raise Failure(what)


def free_port():
    """A port the kernel just gave out for 127.0.0.1 (bind to 0, read it, release it)."""
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


# ---- problems.json: the one list of problem types ----

with open(os.path.join(ROOT, "proto", "problems.json")) as _f:
    _PROBLEMS = json.load(_f)
TYPE_PREFIX = _PROBLEMS["type_prefix"]
PROBLEMS = {p["slug"]: p for p in _PROBLEMS["problems"]}


# ---- the optional schema check ----

class SchemaCheck:
    """Validates JSON responses against proto/openapi.yaml with tests/api/schema.py.

    Disabled (with the reason in `why_off`) while either file is missing or does not load.
    Errors found are kept in `errors` until the runner takes them after each test."""

    def __init__(self):
        self.spec = None
        self.module = None
        self.why_off = None
        self.errors = []
        self.by_route = {}  # (method, template, status) -> {error: [count, path, test]}
        self.current_test = ""
        self.checked = 0
        self.templates = []
        spec_path = os.path.join(ROOT, "proto", "openapi.yaml")
        mod_path = os.path.join(os.path.dirname(__file__), "schema.py")
        if not os.path.exists(mod_path):
            self.why_off = "tests/api/schema.py does not exist yet"
            return
        if not os.path.exists(spec_path):
            self.why_off = "proto/openapi.yaml does not exist yet"
            return
        try:
            sys.path.insert(0, os.path.dirname(__file__))
            import schema  # noqa: E402  (the other engineer's module)
            self.module = schema
            self.spec = self._load(schema, spec_path)
            if not hasattr(schema, "validate_response"):
                raise RuntimeError("schema.py has no validate_response")
            self.templates = [(t, self._template_regex(t)) for t in self.spec.get("paths", {})]
        except Exception as e:  # a half-written schema.py must not stop the API tests
            self.spec = None
            self.why_off = f"schema.py / openapi.yaml did not load: {type(e).__name__}: {e}"

    @staticmethod
    def _load(schema, path):
        for name in ("load_spec", "load_openapi", "load_file", "load"):
            fn = getattr(schema, name, None)
            if callable(fn):
                spec = fn(path)
                if isinstance(spec, dict):
                    return spec
        text = open(path, encoding="utf-8").read()
        for name in ("load_yaml", "parse_yaml", "loads", "yaml_load", "parse"):
            fn = getattr(schema, name, None)
            if callable(fn):
                spec = fn(text)
                if isinstance(spec, dict):
                    return spec
        raise RuntimeError("no loader found in schema.py (tried load_spec, load_openapi, "
                           "load_file, load, load_yaml, parse_yaml, loads, yaml_load, parse)")

    @staticmethod
    def _template_regex(template):
        parts = re.split(r"(\{[^}]+\})", template)
        rx = "".join("[^/]+" if p.startswith("{") else re.escape(p) for p in parts)
        return re.compile("^" + rx + "$")

    def template_of(self, path):
        path = urllib.parse.urlsplit(path).path
        find = getattr(self.module, "find_route", None)
        if callable(find):
            return find(self.spec, path)
        exact = [t for t, rx in self.templates if t == path]
        if exact:
            return exact[0]
        for t, rx in self.templates:
            if rx.match(path):
                return t
        return None

    def check(self, resp):
        """Check one response (status, media type, JSON body, headers) against the document."""
        if self.spec is None:
            return
        template = self.template_of(resp.path)
        ctype = resp.header("Content-Type")
        body_json = None
        if resp.media_type == "application/json" or resp.media_type.endswith("+json"):
            if resp.body:
                try:
                    body_json = json.loads(resp.body)
                except ValueError:
                    self._record(resp, template, f"{resp.method} {template} -> {resp.status}: "
                                 f"says {ctype} but the body is not JSON: {resp.body[:80]!r}")
                    return
        try:
            errs = self.module.validate_response(self.spec, resp.method, template, resp.status,
                                                 ctype, body_json, headers=resp.headers)
        except TypeError:  # an older validate_response without headers=
            errs = self.module.validate_response(self.spec, resp.method, template, resp.status,
                                                 ctype, body_json)
        except Exception as e:
            errs = [f"validate_response raised {type(e).__name__}: {e}"]
        self.checked += 1
        for e in errs or []:
            self._record(resp, template, e)

    def _record(self, resp, template, e):
        self.errors.append(e)
        key = (resp.method.upper(), template or "<unknown route>", resp.status)
        seen = self.by_route.setdefault(key, {})
        if e not in seen:
            seen[e] = [0, resp.path[:160], self.current_test]
        seen[e][0] += 1

    def take_errors(self):
        errs, self.errors = self.errors, []
        return errs


SCHEMA = SchemaCheck()


# ---- responses and the client ----

def _no_constants(name):
    raise ValueError(f"{name} is not JSON")


class Response:
    def __init__(self, status, reason, headers, body, method="GET", path=""):
        self.status = status
        self.reason = reason
        self.headers = headers  # list of (name, value)
        self.body = body
        self.method = method
        self.path = path
        self._json = None

    def header(self, name, default=None):
        name = name.lower()
        for k, v in self.headers:
            if k.lower() == name:
                return v
        return default

    def header_all(self, name):
        name = name.lower()
        return [v for k, v in self.headers if k.lower() == name]

    @property
    def media_type(self):
        return (self.header("Content-Type") or "").split(";")[0].strip().lower()

    @property
    def text(self):
        return self.body.decode("utf-8", errors="replace")

    @property
    def json(self):
        if self._json is None:
            try:
                self._json = json.loads(self.body, parse_constant=_no_constants)
            except ValueError as e:
                raise Failure(f"{self.method} {self.path} -> {self.status}: body is not JSON "
                              f"({e}): {self.body[:200]!r}")
        return self._json

    def brief(self):
        body = self.text
        return f"{self.method} {self.path} -> {self.status} {self.media_type}: {body[:300]}"

    def __repr__(self):
        return self.brief()


class Client:
    """One daemon's address and token; every call opens a fresh connection."""

    def __init__(self, port, token=None, host="127.0.0.1"):
        self.host = host
        self.port = port
        self.token = token

    @property
    def base(self):
        return f"http://{self.host}:{self.port}"

    def request(self, method, path, body=None, headers=None, timeout=30, token=True,
                chunked=False, validate=True):
        hdrs = dict(headers or {})
        if token and self.token and "Authorization" not in hdrs:
            hdrs["Authorization"] = f"Bearer {self.token}"
        if isinstance(body, str):
            body = body.encode()
        conn = http.client.HTTPConnection(self.host, self.port, timeout=timeout)
        try:
            if chunked:
                conn.request(method, path, body=iter_chunks(body), headers=hdrs,
                             encode_chunked=True)
            else:
                conn.request(method, path, body=body, headers=hdrs)
            r = conn.getresponse()
            data = r.read()
            resp = Response(r.status, r.reason, r.getheaders(), data, method, path)
        finally:
            conn.close()
        if validate:
            validate_json(resp)
        return resp

    def get(self, path, **kw):
        return self.request("GET", path, **kw)

    def delete(self, path, **kw):
        return self.request("DELETE", path, **kw)

    def post(self, path, body=None, content_type=None, **kw):
        headers = dict(kw.pop("headers", None) or {})
        if content_type:
            headers["Content-Type"] = content_type
        return self.request("POST", path, body=body, headers=headers, **kw)

    def post_json(self, path, obj, **kw):
        body = obj if isinstance(obj, (bytes, str)) else json.dumps(obj)
        return self.post(path, body, "application/json", **kw)

    def health(self, timeout=5):
        return self.get("/v1/health", timeout=timeout)


def iter_chunks(body, size=65536):
    for i in range(0, len(body or b""), size):
        yield body[i:i + size]


def validate_json(resp):
    """Every response the Client gets goes through the schema check (JSON bodies against
    their schemas; other bodies for their media type and headers)."""
    SCHEMA.check(resp)


# ---- raw sockets: clients that misbehave ----

def raw_connect(port, timeout=10):
    s = socket.create_connection(("127.0.0.1", port), timeout=timeout)
    s.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
    return s


def rst_close(s):
    """Close with a TCP reset rather than a FIN (SO_LINGER 0)."""
    import struct
    try:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
    except OSError:
        pass
    s.close()


def read_response(s, timeout=10, method="GET", path=""):
    """Read one HTTP/1.1 response from a raw socket; None if the peer closed first."""
    s.settimeout(timeout)
    data = b""
    try:
        while b"\r\n\r\n" not in data:
            chunk = s.recv(65536)
            if not chunk:
                break
            data += chunk
    except (ConnectionResetError, BrokenPipeError, socket.timeout):
        pass
    if b"\r\n\r\n" not in data:
        return None
    head, rest = data.split(b"\r\n\r\n", 1)
    lines = head.decode("latin-1").split("\r\n")
    parts = lines[0].split(" ", 2)
    status = int(parts[1])
    headers = []
    for line in lines[1:]:
        if ":" in line:
            k, v = line.split(":", 1)
            headers.append((k.strip(), v.strip()))
    resp = Response(status, parts[2] if len(parts) > 2 else "", headers, b"", method, path)
    length = resp.header("Content-Length")
    try:
        if length is not None:
            n = int(length)
            while len(rest) < n:
                chunk = s.recv(65536)
                if not chunk:
                    break
                rest += chunk
            resp.body = rest[:n]
        elif (resp.header("Transfer-Encoding") or "").lower() == "chunked":
            resp.body = dechunk(s, rest)
        else:
            resp.body = rest
    except (ConnectionResetError, socket.timeout):
        resp.body = rest
    return resp


def dechunk(s, buf):
    out = b""
    while True:
        while b"\r\n" not in buf:
            more = s.recv(65536)
            if not more:
                return out
            buf += more
        line, buf = buf.split(b"\r\n", 1)
        n = int(line.split(b";")[0], 16)
        if n == 0:
            return out
        while len(buf) < n + 2:
            more = s.recv(65536)
            if not more:
                return out + buf[:n]
            buf += more
        out += buf[:n]
        buf = buf[n + 2:]


def send_all_tolerant(s, data):
    """Send, and report whether the peer took it all (it may reply and close early)."""
    try:
        s.sendall(data)
        return True
    except (BrokenPipeError, ConnectionResetError, socket.timeout):
        return False


# ---- daemons ----

class Daemon:
    """`meshd serve` on a free loopback port, its stderr in a file."""

    def __init__(self, meshd, name, args=(), env=None, token=None, data_dir=None,
                 env_port=None):
        self.meshd = meshd
        self.name = name
        self.args = list(args)
        self.env = dict(env or {})
        self.token = token
        self.data_dir = data_dir
        self.proc = None
        self.port = None
        self.stderr_path = None
        self.restarts = 0
        self.env_port = env_port  # the port is in MESHD_LISTEN: pass no --listen flag

    def start(self, timeout=20):
        self.port = self.env_port or free_port()
        tag = f"{self.name}-{self.restarts}" if self.restarts else self.name
        self.stderr_path = os.path.join(TMP, f"daemon-{tag}.stderr")
        args = [self.meshd, "serve", *([] if self.env_port else
                                       ["--listen", f"127.0.0.1:{self.port}"]), *self.args]
        if self.data_dir:
            args += ["--data-dir", self.data_dir]
        env = dict(os.environ)
        env.update(self.env)
        env.setdefault("ASAN_OPTIONS", "detect_leaks=1:abort_on_error=0")
        self.err_file = open(self.stderr_path, "wb")
        self.proc = subprocess.Popen(args, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                     stderr=self.err_file, env=env, cwd=ROOT)
        self.client = Client(self.port, self.token)
        deadline = time.monotonic() + timeout
        last = None
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise Failure(f"daemon {self.name} exited with {self.proc.returncode} at start "
                              f"({' '.join(args[1:])}): {self.stderr_tail()}")
            try:
                r = self.client.get("/v1/health", timeout=2, validate=False)
                if r.status == 200:
                    return self
                last = r.brief()
            except OSError as e:
                last = repr(e)
            time.sleep(0.05)
        self.kill()
        raise Failure(f"daemon {self.name} did not answer /v1/health within {timeout}s "
                      f"(last: {last}): {self.stderr_tail()}")

    def alive(self):
        return self.proc is not None and self.proc.poll() is None

    def stderr_text(self):
        try:
            with open(self.stderr_path, "rb") as f:
                return f.read().decode("utf-8", errors="replace")
        except (OSError, TypeError):
            return ""

    def stderr_tail(self, n=1500):
        text = self.stderr_text()
        return ("stderr: ..." + text[-n:]) if text else "stderr empty"

    def sanitizer_reports(self):
        text = self.stderr_text()
        return [m for m in SANITIZER_MARKS if m in text]

    def stop(self, timeout=40, expect_running=True):
        """SIGTERM; returns a list of problems (exit code, time, sanitizer reports).
        expect_running=False: the test already signalled it; only check how it exited."""
        problems = []
        if self.proc is None:
            return problems
        if not expect_running:
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                problems.append(f"still running {timeout}s after the test's signal; killed")
                self.proc.kill()
                self.proc.wait()
            if self.proc.returncode != 0 and not problems:
                problems.append(f"exit code {self.proc.returncode} after the signal")
        elif self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            t0 = time.monotonic()
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                problems.append(f"did not exit within {timeout}s of SIGTERM; killed")
                self.proc.kill()
                self.proc.wait()
            self.stop_seconds = time.monotonic() - t0
            if self.proc.returncode != 0 and not problems:
                problems.append(f"exit code {self.proc.returncode} after SIGTERM")
        else:
            problems.append(f"had already exited with {self.proc.returncode} before SIGTERM")
        self.err_file.close()
        for m in self.sanitizer_reports():
            problems.append(f"stderr has a sanitizer report ({m})")
        if problems:
            problems.append(self.stderr_tail(3000))
        self.proc = None
        return problems

    def kill(self):
        """SIGKILL, no checks of the exit (the point is that it did not get to clean up)."""
        if self.proc is not None and self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()
        if self.proc is not None:
            self.err_file.close()
        self.proc = None

    def restart(self):
        problems = self.stop()
        self.restarts += 1
        self.start()
        return problems


# ---- checks shared by many tests ----

def expect_problem(resp, status, slug, param=None, line=None, where="", table_status=True):
    """The response is the problem `slug` with every documented member.
    table_status=False: a documented exception where the HTTP status is not the one
    problems.json gives the slug (queue-full on /v1/ready is 503)."""
    ctx = f"{where + ': ' if where else ''}{resp.brief()}"
    expect(resp.status == status, f"want {status} {slug}; got {ctx}")
    expect(resp.media_type == "application/problem+json",
           f"want Content-Type application/problem+json; got {resp.header('Content-Type')!r} "
           f"({ctx})")
    p = resp.json
    expect(isinstance(p, dict), f"problem body is not an object: {ctx}")
    expect(p.get("type") == TYPE_PREFIX + slug, f"want type {TYPE_PREFIX + slug}; got {ctx}")
    if slug in PROBLEMS:
        expect(p.get("title") == PROBLEMS[slug]["title"],
               f"title {p.get('title')!r} is not problems.json's {PROBLEMS[slug]['title']!r}")
        if table_status:
            expect(PROBLEMS[slug]["status"] == status, f"problems.json says {slug} is "
                   f"{PROBLEMS[slug]['status']}, the test expects {status}")
    expect(p.get("status") == status, f"problem status member {p.get('status')!r} != {status}")
    expect(isinstance(p.get("detail"), str) and p["detail"],
           f"problem has no detail: {ctx}")
    inst = urllib.parse.urlsplit(resp.path).path
    # the raw or the decoded path (cut at a NUL; a very long one may be shortened)
    decoded = urllib.parse.unquote(inst).split("\0")[0]
    got = p.get("instance")
    expect(got in (inst, urllib.parse.unquote(inst), decoded) or
           (isinstance(got, str) and len(inst) > 256 and len(got) >= 64 and
            (inst.startswith(got) or decoded.startswith(got))),
           f"instance {str(got)[:100]!r} != request path {inst[:100]!r}")
    if param is not None:
        expect(p.get("param") == param, f"want param {param!r}; got {ctx}")
    if line is not None:
        expect(p.get("line") == line, f"want line {line}; got {ctx}")
    expect(resp.header("Cache-Control") == "no-store",
           f"problem response Cache-Control {resp.header('Cache-Control')!r} != 'no-store'")
    return p


def dict_diff(a, b):
    """The keys whose values differ between two dicts, as {key: (a, b)}."""
    return {k: (a.get(k, "<absent>"), b.get(k, "<absent>")) for k in sorted(set(a) | set(b))
            if a.get(k, "<absent>") != b.get(k, "<absent>")}


def expect_problem_object(p, slug, status, where=""):
    """A problem object embedded in a job's `error`."""
    expect(isinstance(p, dict), f"{where}: error is not a problem object: {p!r}")
    expect(p.get("type") == TYPE_PREFIX + slug, f"{where}: want error type {slug}; got {p!r}")
    expect(p.get("status") == status, f"{where}: want error status {status}; got {p!r}")
    if slug in PROBLEMS:
        expect(p.get("title") == PROBLEMS[slug]["title"], f"{where}: title {p.get('title')!r}")
    expect(isinstance(p.get("detail"), str) and p["detail"], f"{where}: no detail in {p!r}")


def poll_job(client, job_id, until=("succeeded", "failed", "canceled"), timeout=60,
             interval=0.02, seen=None):
    """GET the job until its status is in `until`; `seen` collects every job object."""
    deadline = time.monotonic() + timeout
    while True:
        r = client.get(f"/v1/jobs/{job_id}")
        expect(r.status == 200, f"polling job {job_id}: {r.brief()}")
        job = r.json
        if seen is not None:
            seen.append((time.monotonic(), job))
        if job.get("status") in until:
            return job
        if time.monotonic() > deadline:
            raise Failure(f"job {job_id} still {job.get('status')} (progress "
                          f"{job.get('progress')}, stage {job.get('stage')!r}) after {timeout}s")
        time.sleep(interval)


def metrics_samples(text):
    """Prometheus text -> {(name, frozenset(labels.items())): value}."""
    out = {}
    rx = re.compile(r'^([a-zA-Z_:][a-zA-Z0-9_:]*)(\{(.*)\})?\s+(\S+)')
    lab = re.compile(r'([a-zA-Z_][a-zA-Z0-9_]*)="((?:[^"\\]|\\.)*)"')
    for line in text.splitlines():
        if not line or line.startswith("#"):
            continue
        m = rx.match(line)
        if not m:
            continue
        labels = frozenset(lab.findall(m.group(3) or ""))
        try:
            out[(m.group(1), labels)] = float(m.group(4))
        except ValueError:
            pass
    return out


def metric(samples, name, **labels):
    """The sum of `name` over the samples whose labels include `labels`."""
    want = set(labels.items())
    return sum(v for (n, ls), v in samples.items() if n == name and want <= set(ls))
