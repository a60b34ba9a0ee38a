#!/usr/bin/env python3
"""Tests of the Python client (clients/python/meshd_client) against real daemons.

Usage: test_client.py [PATH/TO/meshd] [-k NAME]... ($MESHD when no path is given).
Starts `meshd serve` on free 127.0.0.1 ports (like tests/api), plus tiny local HTTP servers
that misbehave on purpose (short bodies, Retry-After, non-problem errors). Tests that need
../shared/meshes skip when it is absent. Prints one closing line
"python-client: N passed, N failed, N skipped"; exits 1 on any failure.
"""
import http.server
import io
import json
import math
import os
import re
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
import traceback

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.abspath(os.path.join(HERE, "..", "..", ".."))
# MESHD_CLIENT_INSTALLED=1 (tests/run.sh, after pip install ./clients/python into a venv):
# the suite tests the installed package, not the checkout's copy
INSTALLED = os.environ.get("MESHD_CLIENT_INSTALLED") == "1"
if not INSTALLED:
    sys.path.insert(0, os.path.dirname(HERE))
import meshd_client  # noqa: E402
from meshd_client import Client, MeshdError, Mesh  # noqa: E402

ARGS = [a for i, a in enumerate(sys.argv[1:], 1) if a != "-k" and sys.argv[i - 1] != "-k"]
FILTERS = [a for i, a in enumerate(sys.argv) if i > 0 and sys.argv[i - 1] == "-k"]
MESHD = os.path.abspath(ARGS[0] if ARGS else os.environ.get("MESHD", "build/meshd"))
SHARED = os.environ.get("MESHD_SHARED_MESHES", os.path.join(ROOT, "..", "shared", "meshes"))
TMP = tempfile.mkdtemp(prefix="meshd-pyclient-")
HEX32 = re.compile(r"^[0-9a-f]{32}$")
for _v in ("http_proxy", "HTTP_PROXY", "all_proxy", "ALL_PROXY"):  # loopback only, no proxy
    os.environ.pop(_v, None)

# the closed octahedron of tests/data (6 vertices, 8 faces), as bytes
with open(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "..", "tests", "data",
                       "octahedron.obj"), "rb") as _f:
    OCTAHEDRON = _f.read()

# smooth, taubin, 10000 λ/μ pairs on a 4608-vertex torus: ~10 s of work, progress
# reported all along, so it is running (and cancelable) for as long as a test needs
SLOW = ("smooth", {"method": "taubin", "iterations": 10000})


def torus(n=48, m=24, R=1.0, r=0.4):
    """OBJ bytes of a regular torus grid, n x m vertices, faces counter-clockwise."""
    lines = [f"# torus {n} x {m}"]
    for i in range(n):
        for j in range(m):
            u, v = 2 * math.pi * i / n, 2 * math.pi * j / m
            lines.append("v %.6f %.6f %.6f" % ((R + r * math.cos(v)) * math.cos(u),
                                               (R + r * math.cos(v)) * math.sin(u),
                                               r * math.sin(v)))
    for i in range(n):
        for j in range(m):
            a, b = i * m + j + 1, (i + 1) % n * m + j + 1
            c, d = (i + 1) % n * m + (j + 1) % m + 1, i * m + (j + 1) % m + 1
            lines += [f"f {a} {b} {c}", f"f {a} {c} {d}"]
    return ("\n".join(lines) + "\n").encode()


class Skip(Exception):
    pass


class Failure(AssertionError):
    pass


def expect(cond, what):
    if not cond:
        raise Failure(what)


def raises(fn, where):
    """Call fn, which must raise MeshdError; return the error."""
    try:
        got = fn()
    except MeshdError as e:
        return e
    raise Failure(f"{where}: returned {str(got)[:200]!r} instead of raising MeshdError")


def expect_problem(e, status, slug, where, param=None):
    """e carries the daemon's problem `slug` with its documented members, and says them."""
    expect(e.status == status, f"{where}: status {e.status} != {status} ({e.problem})")
    expect(e.type == "urn:meshd:problem:" + slug, f"{where}: type {e.type} != {slug}")
    expect(e.slug == slug, f"{where}: slug {e.slug}")
    expect(e.title == PROBLEMS[slug], f"{where}: title {e.title!r} != {PROBLEMS[slug]!r}")
    expect(isinstance(e.detail, str) and e.detail, f"{where}: no detail in {e.problem}")
    expect(e.title in str(e) and e.detail in str(e), f"{where}: str(e) = {str(e)!r} does "
           "not say the title and the detail")
    if param is not None:
        expect(e.param == param, f"{where}: param {e.param!r} != {param!r}")


with open(os.path.join(ROOT, "proto", "problems.json")) as _f:
    PROBLEMS = {p["slug"]: p["title"] for p in json.load(_f)["problems"]}


def free_port():
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def shared(name):
    path = os.path.join(SHARED, name)
    if not os.path.exists(path):
        raise Skip(f"{path} not found (../shared/meshes is absent)")
    return path


# ---- daemons ----

class Daemon:
    """`meshd serve` on a free loopback port; started on first use, stopped at the end."""

    def __init__(self, name, args=(), token=None):
        self.name, self.args, self.token = name, list(args), token
        self.proc = None

    def start(self):
        if self.proc is not None:
            return self
        self.port = free_port()
        args = [MESHD, "serve", "--listen", f"127.0.0.1:{self.port}", *self.args]
        if self.token:
            path = os.path.join(TMP, f"{self.name}.token")
            with open(path, "w") as f:
                f.write(self.token + "\n")
            args += ["--token-file", path]
        self.err_path = os.path.join(TMP, f"{self.name}.stderr")
        self.err = open(self.err_path, "wb")
        self.proc = subprocess.Popen(args, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                     stderr=self.err, cwd=ROOT)
        self.url = f"http://127.0.0.1:{self.port}"
        probe = Client(self.url, timeout=2, retries=0)
        deadline = time.monotonic() + 20
        while True:
            if self.proc.poll() is not None:
                raise Failure(f"daemon {self.name} exited {self.proc.returncode}: "
                              f"{self.stderr()[-800:]}")
            try:
                if probe.ready():
                    return self
            except MeshdError:
                pass
            if time.monotonic() > deadline:
                raise Failure(f"daemon {self.name}: /v1/ready not 200 within 20 s")
            time.sleep(0.05)

    def client(self, **kw):
        self.start()
        kw.setdefault("token", self.token)
        return Client(self.url, **kw)

    def stderr(self):
        try:
            return open(self.err_path, "rb").read().decode("utf-8", "replace")
        except OSError:
            return ""

    def stop(self):
        """SIGTERM; a list of problems (exit code, a sanitizer report)."""
        if self.proc is None:
            return []
        problems = []
        self.proc.send_signal(signal.SIGTERM)
        try:
            self.proc.wait(40)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
            problems.append(f"daemon {self.name} did not exit within 40 s of SIGTERM")
        if self.proc.returncode != 0:
            problems.append(f"daemon {self.name} exited {self.proc.returncode}")
        self.err.close()
        for mark in ("AddressSanitizer", "LeakSanitizer", "runtime error:"):
            if mark in self.stderr():
                problems.append(f"daemon {self.name} stderr has a sanitizer report ({mark})")
        self.proc = None
        return problems


MAIN = Daemon("main", ["--workers", "2", "--queue", "16"])
# one worker, one queue slot: two jobs fill it; a 2 s job timeout; a token
TIGHT = Daemon("tight", ["--workers", "1", "--queue", "1", "--job-timeout", "2"],
               token="s3cret-token")


def cancel_quietly(c, job):
    try:
        c.cancel(job)
    except MeshdError:
        pass


def wait_running(c, job, timeout=20):
    deadline = time.monotonic() + timeout
    while True:
        j = c.job(job)
        if j["status"] != "queued":
            return j
        expect(time.monotonic() < deadline, f"job {j['id']} still queued after {timeout} s")
        time.sleep(0.02)


# ---- misbehaving HTTP servers ----

class FakeServer:
    """A threaded local HTTP server whose handler(h) answers every request (h is the
    BaseHTTPRequestHandler); `seen` records (time, method, path) of each request."""

    def __init__(self, handler):
        seen = self.seen = []

        class H(http.server.BaseHTTPRequestHandler):
            protocol_version = "HTTP/1.1"

            def log_message(self, *a):
                pass

            def _any(self):
                seen.append((time.monotonic(), self.command, self.path))
                n = int(self.headers.get("Content-Length") or 0)
                self.body = self.rfile.read(n) if n else b""
                handler(self)

            do_GET = do_POST = do_DELETE = _any

        self.httpd = http.server.ThreadingHTTPServer(("127.0.0.1", 0), H)
        self.httpd.daemon_threads = True
        self.url = f"http://127.0.0.1:{self.httpd.server_address[1]}"
        threading.Thread(target=self.httpd.serve_forever, daemon=True).start()

    def close(self):
        self.httpd.shutdown()
        self.httpd.server_close()


def answer(h, status, body, ctype="application/json", headers=(), length=None, cut=None):
    """Send status, headers and body; length: the Content-Length to claim; cut: bytes of
    the body actually sent before the connection is closed."""
    body = body.encode() if isinstance(body, str) else body
    h.send_response(status)
    h.send_header("Content-Type", ctype)
    h.send_header("Content-Length", str(len(body) if length is None else length))
    for k, v in headers:
        h.send_header(k, v)
    if cut is not None:
        h.send_header("Connection", "close")
    h.end_headers()
    h.wfile.write(body if cut is None else body[:cut])
    h.wfile.flush()
    if cut is not None:
        h.close_connection = True
        try:
            h.connection.shutdown(socket.SHUT_RDWR)
        except OSError:
            pass


def fake_job(status, **kw):
    j = {"id": "ab" * 16, "status": status, "operation": "curvature", "mesh": "cd" * 16,
         "params": {}, "progress": 0.5, "stage": "curvature", "error": None, "result": None}
    j.update(kw)
    return json.dumps(j)


# ---- the tests: a real daemon ----

TESTS = []


def case(fn):
    TESTS.append(fn)
    return fn


@case
def test_upload_submit_wait_result_octahedron():
    c = MAIN.client(numpy=False)
    facts = c.upload(OCTAHEDRON)
    expect(HEX32.match(facts["id"]), f"mesh id {facts['id']!r}")
    expect(facts["vertices"] == 6 and facts["faces"] == 8 and facts["genus"] == 0, facts)
    job = c.submit(facts, "curvature", {"method": "cotan"})
    expect(HEX32.match(job["id"]) and job["status"] in ("queued", "running", "succeeded"), job)
    expect(job["params"] == {"method": "cotan", "fit_rings": 2, "weights": "cotan"}, f"resolved {job['params']}")
    done = c.wait(job, timeout=30)
    expect(done["status"] == "succeeded", done)
    m = c.result(done)
    expect(isinstance(m, Mesh) and m.vertex_count == 6 and m.face_count == 8, repr(m))
    expect(m.job == done["id"], f"Mesh.job {m.job} != {done['id']}")
    expect(m.vertices[0] == [1, 0, 0] and m.faces[0] == [0, 2, 4],
           f"first vertex/face {m.vertices[0]} {m.faces[0]} (0-based, in file order)")
    expect(set(m.fields) >= {"normal", "vertex_area", "mean_curvature", "gaussian_curvature"},
           f"fields {list(m.fields)}")
    expect(m.dims["normal"] == 3 and m.dims["mean_curvature"] == 1, m.dims)
    expect(len(m.fields["normal"]) == 6 and all(len(n) == 3 for n in m.fields["normal"]),
           "normal: 6 rows of 3")
    # outward normals: along the position on this octahedron
    for p, n in zip(m.vertices, m.fields["normal"]):
        expect(sum(a * b for a, b in zip(p, n)) > 0.99, f"normal {n} at {p} is not outward")
    # Gauss-Bonnet: the integral of K over the closed genus-0 surface is 4 pi
    total = sum(k * a for k, a in zip(m.fields["gaussian_curvature"], m.fields["vertex_area"]))
    expect(abs(total - 4 * math.pi) < 1e-9, f"sum K*A = {total}, want 4 pi")
    expect(m.stats.get("method") == "cotan" and
           abs(m.stats["gauss_bonnet_sum"] - 4 * math.pi) < 1e-9, f"stats {m.stats}")
    # the same job object again: result() of a succeeded job is repeatable
    expect(c.result(done, format="json").vertex_count == 6, "second result()")


@case
def test_spot_pipeline_chains_jobs_and_downloads_every_format():
    path = shared("spot.obj")
    c = MAIN.client(numpy=False)
    facts = c.upload(path)
    expect(facts["vertices"] == 2930 and facts["faces"] == 5856 and facts["format"] == "obj",
           facts)
    curv = c.wait(c.submit(facts, "curvature"), timeout=60)
    expect(curv["params"]["method"] == "fit", curv["params"])
    smooth = c.wait(c.submit(curv, "smooth", {"method": "taubin", "iterations": 3}),
                    timeout=60)
    expect(smooth["mesh"] == curv["result"]["mesh"], "the smooth job's input is the "
           f"curvature result: {smooth['mesh']} != {curv['result']['mesh']}")
    m = c.result(curv)
    expect(m.vertex_count == 2930 and m.face_count == 5856, repr(m))
    h = m.fields["mean_curvature"]
    expect(len(h) == 2930 and all(isinstance(x, float) for x in h), "mean_curvature")
    ply = c.result(smooth, "ply")
    head = ply[:ply.index(b"end_header\n") + 11].decode()
    expect(head.startswith("ply\nformat binary_little_endian 1.0\n") and
           "element vertex 2930\n" in head and "element face 5856\n" in head, head)
    obj = c.result(curv, "obj").decode()
    nv = sum(1 for ln in obj.splitlines() if ln.startswith("v "))
    nf = sum(1 for ln in obj.splitlines() if ln.startswith("f "))
    expect((nv, nf) == (2930, 5856), f"OBJ has {nv} v and {nf} f lines")


@case
def test_result_formats_obj_ply_json_and_out_files():
    c = MAIN.client(numpy=False)
    job = c.wait(c.submit(c.upload(OCTAHEDRON), "curvature"), timeout=30)
    obj = c.result(job, "obj")
    expect(isinstance(obj, bytes) and obj.count(b"\nv ") + obj.startswith(b"v ") == 6 and
           obj.count(b"\nf ") == 8 and obj.count(b"\nvn ") == 6,
           f"OBJ: {obj[:200]!r}")
    expect(obj.job == job["id"], f"Download.job {obj.job}")
    ply = c.result(job, "ply")
    end = ply.index(b"end_header\n") + len(b"end_header\n")
    header = ply[:end].decode().splitlines()
    props = [ln.split()[1] for ln in header if ln.startswith("property ") and
             not ln.startswith("property list")]
    size = {"float": 4, "double": 8, "uchar": 1, "int": 4, "uint": 4}
    vbytes = sum(size[t] for t in props)
    expect("element vertex 6" in header and "element face 8" in header, header)
    expect(len(ply) - end == 6 * vbytes + 8 * (1 + 3 * 4),
           f"PLY body {len(ply) - end} bytes; the header says {6 * vbytes + 8 * 13}")
    raw = c.result(job, "json", raw=True)
    doc = json.loads(raw)
    expect(doc["vertex_count"] == 6 and "mean_curvature" in doc["fields"], list(doc))
    for fmt, want in (("obj", obj), ("ply", ply), ("json", raw)):
        path = os.path.join(TMP, f"octa.{fmt}")
        expect(c.result(job, fmt, out=path) == path, "out= returns the path")
        got = open(path, "rb").read()
        expect(got == want, f"{fmt}: the file out= wrote differs from the bytes result() gave")
        expect(not os.path.exists(path + ".part"), f"{path}.part left behind")
        buf = io.BytesIO()
        c.result(job, fmt, out=buf)
        expect(buf.getvalue() == want, f"{fmt}: out=<file> differs")


@case
def test_draco_bytes_with_options_and_drc_uploads():
    c = MAIN.client(numpy=False)
    job = c.wait(c.submit(c.upload(OCTAHEDRON), "curvature"), timeout=30)
    try:
        drc = c.result(job, "drc")
    except MeshdError as e:
        if e.param == "format":
            raise Skip(f"this meshd does not write Draco yet ({e})")
        raise
    expect(drc.startswith(b"DRACO") and drc.job == job["id"], drc[:16])
    exact = c.result(job, "drc", options={"draco_qp": 0})
    expect(exact.startswith(b"DRACO") and exact != drc, "draco_qp=0 gives other bytes")
    e = raises(lambda: c.result(job, "drc", options={"draco_qp": 99}), "draco_qp=99")
    expect_problem(e, 400, "invalid-parameter", "draco_qp=99", param="draco_qp")
    out = c.process(OCTAHEDRON, "curvature", {"draco_cl": 0}, format="drc")
    expect(out.startswith(b"DRACO") and HEX32.match(out.job or ""), out[:16])
    path = os.path.join(TMP, "octa.drc")
    with open(path, "wb") as f:
        f.write(exact)
    facts = c.upload(path)  # application/x-draco from the extension
    expect(facts["format"] == "drc" and facts["vertices"] == 6 and facts["faces"] == 8, facts)
    facts = c.upload(exact)  # bytes: sniffed
    expect(facts["format"] == "drc", facts)
    m = c.result(facts)  # json of the uploaded Draco mesh
    expect(m.vertex_count == 6 and "mean_curvature" in m.fields, repr(m))


@case
def test_picture_of_a_remesh_job():
    c = MAIN.client(numpy=False)
    job = c.wait(c.submit(c.upload(OCTAHEDRON), "remesh", {"target_vertices": 200}), timeout=60)
    png = c.picture(job)
    expect(bytes(png)[:4] == b"\x89PNG" and png.content_type == "image/png", f"picture {bytes(png)[:8]!r}")
    out = os.path.join(TMP, "importance.png")
    expect(c.picture(job, out=out) == out and open(out, "rb").read() == bytes(png), "picture(out=)")
    other = c.wait(c.submit(c.upload(OCTAHEDRON), "curvature"), timeout=30)
    try:
        c.picture(other)
        raise AssertionError("a curvature job has no picture")
    except MeshdError as e:
        expect(e.status == 404, str(e))


@case
def test_a_pipeline_in_one_job():
    c = MAIN.client(numpy=False)
    job = c.wait(c.submit(c.upload(OCTAHEDRON), ["curvature", ("geodesic", {"sources": [0]})]), timeout=60)
    expect(job["operation"] == "curvature,geodesic" and len(job["result"]["steps"]) == 2, job["operation"])
    m = c.result(job)
    expect("mean_curvature" in m.fields and "distance" in m.fields, list(m.fields))
    # and in one round trip: the operations joined by commas, STEP.NAME for one step's
    m = c.process(OCTAHEDRON, "curvature,geodesic", {"geodesic.sources": [0], "1.method": "cotan"})
    job = c.job(m.job)
    expect(job["operation"] == "curvature,geodesic" and job["steps"][0]["params"]["method"] == "cotan", job)
    expect("mean_curvature" in m.fields and "distance" in m.fields, list(m.fields))


@case
def test_process_one_round_trip():
    c = MAIN.client(numpy=False)
    m = c.process(OCTAHEDRON, "curvature", {"method": "cotan"})
    expect(isinstance(m, Mesh) and m.vertex_count == 6, repr(m))
    expect(HEX32.match(m.job or ""), f"process: job id {m.job!r}")
    expect(m.stats.get("method") == "cotan", f"stats {m.stats}")
    job = c.job(m.job)
    expect(job["status"] == "succeeded" and job["params"]["method"] == "cotan", job)
    # typed params go as text: booleans as true/false, numbers as numbers
    m = c.process(torus(), "smooth", {"method": "laplacian", "fix_boundary": False,
                                      "iterations": 2, "lambda": 0.25})
    p = c.job(m.job)["params"]
    expect(p["fix_boundary"] is False and p["iterations"] == 2 and p["lambda"] == 0.25, p)
    expect(set(m.fields) == {"displacement"} and m.dims["displacement"] == 3, m.fields)
    ply = c.process(OCTAHEDRON, "curvature", format="ply")
    expect(ply.startswith(b"ply\n") and HEX32.match(ply.job or ""), ply[:40])
    path = os.path.join(TMP, "octa-process.obj")
    c.process(OCTAHEDRON, "curvature", format="obj", out=path)
    expect(open(path, "rb").read().count(b"\nvn ") == 6, "process out= OBJ")
    src = os.path.join(TMP, "octa-in.obj")
    with open(src, "wb") as f:
        f.write(OCTAHEDRON)
    expect(c.process(src, "curvature").vertex_count == 6, "process from a path")
    with open(src, "rb") as f:
        expect(c.process(f, "curvature").vertex_count == 6, "process from a file object")
    # lists as text: geodesic sources, and points nested as [[x, y, z]]
    m = c.process(OCTAHEDRON, "geodesic", {"sources": [0, 1], "source_points": [[0, 0, -1]]})
    p = c.job(m.job)["params"]
    expect(p["sources"] == [0, 1] and p["source_points"] == [0, 0, -1], p)
    d = m.fields["distance"]
    expect(d[0] == 0 and d[1] == 0 and d[5] == 0 and min(d) == 0, d)
    job = c.wait(c.submit(c.upload(OCTAHEDRON), "geodesic", {"sources": [2]}))
    expect(job["result"]["stats"]["sources"] == 1, job["result"]["stats"])


@case
def test_problems_raise_meshd_error_with_title_detail_status():
    c = MAIN.client()
    mesh = c.upload(OCTAHEDRON)
    e = raises(lambda: c.submit(mesh, "curvature", {"fit_rings": 9}), "fit_rings=9")
    expect_problem(e, 400, "invalid-parameter", "submit fit_rings=9", param="fit_rings")
    expect("fit_rings" in e.detail and "[1, 4]" in e.detail, e.detail)
    expect(e.problem["instance"] == "/v1/jobs", e.problem)
    e = raises(lambda: c.process(OCTAHEDRON, "curvature", {"method": "quadric"}), "quadric")
    expect_problem(e, 400, "invalid-parameter", "process method=quadric", param="method")
    e = raises(lambda: c.submit(mesh, "unfold"), "unknown operation")
    expect_problem(e, 400, "unknown-operation", "submit unfold")
    e = raises(lambda: c.upload(b"v 0 0 0\nv 1 0 0\nf 1 2 3\n"), "bad OBJ")
    expect_problem(e, 400, "invalid-mesh", "upload face index out of range")
    expect(e.line == 3, f"line {e.line}")
    e = raises(lambda: c.job("0" * 32), "unknown job")
    expect_problem(e, 404, "not-found", "GET unknown job")
    e = raises(lambda: c.submit("f" * 32, "curvature"), "unknown mesh")
    expect_problem(e, 404, "not-found", "submit on an unknown mesh")
    e = raises(lambda: c.result("e" * 32, "obj"), "result of an unknown mesh")
    expect_problem(e, 404, "not-found", "result of an unknown mesh")
    e = raises(lambda: c.result(mesh, "stl"), "format=stl")
    expect_problem(e, 400, "invalid-parameter", "result format=stl", param="format")
    expect(isinstance(e, Exception) and e.retry_after is None, "no Retry-After here")


@case
def test_cancel_running_job_then_wait_raises_job_canceled():
    c = MAIN.client()
    job = c.submit(c.upload(torus(96, 48)), *SLOW)
    try:
        running = wait_running(c, job)
        expect(running["status"] == "running", running)
        after = c.cancel(job)
        expect(after["id"] == job["id"] and after["status"] in ("running", "canceled"), after)
        t0 = time.monotonic()
        e = raises(lambda: c.wait(job, timeout=20), "wait on a canceled job")
        expect(time.monotonic() - t0 < 10, "the cancel took more than 10 s to land")
        expect_problem(e, 409, "job-canceled", "wait on a canceled job")
        expect(e.job and e.job["status"] == "canceled" and e.job["id"] == job["id"], e.job)
        e = raises(lambda: c.result(e.job), "result of a canceled job")
        expect_problem(e, 409, "job-canceled", "result of a canceled job")
        e = raises(lambda: c.submit(e.job, "curvature"), "chaining a canceled job")
        expect(e.slug == "job-canceled", e)
        e = raises(lambda: c.cancel(job), "cancel a finished job")
        expect_problem(e, 409, "conflict", "cancel a canceled job")
    finally:
        cancel_quietly(c, job)


@case
def test_wait_timeout_raises_and_leaves_the_job_running():
    c = MAIN.client()
    job = c.submit(c.upload(torus(96, 48)), *SLOW)
    try:
        polls = []
        t0 = time.monotonic()
        e = raises(lambda: c.wait(job, timeout=0.6, on_progress=polls.append, stream=False), "wait 0.6 s")
        took = time.monotonic() - t0
        expect(e.type == "urn:meshd:client:timeout" and e.slug == "timeout", e.problem)
        expect(e.status is None and e.title and "0.6" in e.detail, e.problem)
        expect(0.55 <= took < 3, f"wait(timeout=0.6) returned after {took:.2f} s")
        expect(e.job and e.job["status"] in ("queued", "running"), e.job)
        expect(3 <= len(polls) <= 20, f"{len(polls)} polls in 0.6 s (backoff from 50 ms)")
        expect(c.job(job)["status"] in ("queued", "running"), "the job stopped on a timeout")
    finally:
        cancel_quietly(c, job)


@case
def test_events_as_they_happen_then_the_job_and_wait_follows_them():
    c = MAIN.client()
    job = c.submit(c.upload(torus(96, 48)), "smooth", {"method": "taubin", "iterations": 1500})
    seen = list(c.events(job))
    last = seen.pop()
    expect(last["event"] == "end" and last["data"]["status"] == "succeeded", last)
    expect(last["data"] == c.job(job), "the end event is the job")
    expect(all(e["event"] == "progress" and e["data"]["id"] == job["id"] for e in seen), seen[:3])
    running = [e["data"] for e in seen if e["data"]["status"] == "running"]
    expect(len(running) >= 5, f"{len(running)} progress events while running")
    expect(all(a["progress"] <= b["progress"] for a, b in zip(running, running[1:])), "in order")
    expect([e["id"] for e in seen] == [str(i + 1) for i in range(len(seen))], "ids 1, 2, ...")
    states = []
    again = c.submit(last["data"], "smooth", {"method": "taubin", "iterations": 1500})
    done = c.wait(again, timeout=60, on_progress=states.append)
    expect(done["status"] == "succeeded" and done["id"] == again["id"], done)
    expect(len(states) >= 5 and all("progress" in p and "stage" in p for p in states), states[:3])
    # a timeout ends a stream that is still going, and names where the job was
    slow = c.submit(last["data"], *SLOW)
    try:
        t0 = time.monotonic()
        e = raises(lambda: c.wait(slow, timeout=0.6), "wait 0.6 s on the stream")
        took = time.monotonic() - t0
        expect(e.slug == "timeout" and e.job["status"] in ("queued", "running"), e.problem)
        expect(0.55 <= took < 3, f"wait(timeout=0.6) on the stream returned after {took:.2f} s")
    finally:
        cancel_quietly(c, slow)


@case
def test_idempotency_key_makes_a_retry_get_the_first_answer():
    c = MAIN.client()
    key = f"py-{time.time()}"
    a = c.upload(OCTAHEDRON, idempotency_key=key + "-u")
    b = c.upload(OCTAHEDRON, idempotency_key=key + "-u")
    expect(a["id"] == b["id"], "the same mesh")
    j1 = c.submit(a, "curvature", idempotency_key=key + "-j")
    j2 = c.submit(a, "curvature", idempotency_key=key + "-j")
    expect(j1["id"] == j2["id"], "the same job")
    e = raises(lambda: c.submit(a, "smooth", idempotency_key=key + "-j"), "another job under the key")
    expect_problem(e, 422, "idempotency-key-reused", "the key of another request")
    p1 = c.process(OCTAHEDRON, "curvature", format="ply", idempotency_key=key + "-p")
    p2 = c.process(OCTAHEDRON, "curvature", format="ply", idempotency_key=key + "-p")
    expect(p1.job == p2.job and bytes(p1) == bytes(p2), "the same job and result")
    c.wait(j1, timeout=30)


@case
def test_a_daemon_without_the_event_stream_is_polled():
    state = {"polls": 0}

    def handler(h):
        if h.path.endswith("/events"):
            answer(h, 404, json.dumps({"type": "urn:meshd:problem:not-found", "status": 404,
                                       "title": "Not found", "detail": "no route"}),
                   ctype="application/problem+json")
            return
        state["polls"] += 1
        answer(h, 200, fake_job("running" if state["polls"] < 3 else "succeeded"))

    s = FakeServer(handler)
    try:
        c = Client(s.url, timeout=5)
        c.sleep = lambda x: None
        expect(c.events("ab" * 16) is None, "events() of a daemon without the route")
        j = c.wait("ab" * 16)
        expect(j["status"] == "succeeded" and state["polls"] == 3, (j, state))
    finally:
        s.close()


@case
def test_wait_backoff_grows_and_is_capped():
    sleeps = []
    c = MAIN.client()
    c.sleep = lambda s: (sleeps.append(s), time.sleep(s))
    job = c.submit(c.upload(torus(96, 48)), *SLOW)
    try:
        raises(lambda: c.wait(job, timeout=2.5, interval=0.05, max_interval=0.4, stream=False), "wait")
    finally:
        cancel_quietly(c, job)
    expect(sleeps and abs(sleeps[0] - 0.05) < 1e-9, f"first sleep {sleeps[:1]}")
    grown = sleeps[:-1]  # the last one may be cut short by the deadline
    expect(all(a - 1e-9 <= b <= 1.5 * a + 1e-9 for a, b in zip(grown, grown[1:])),
           f"the interval does not grow by half each poll: {sleeps}")
    expect(max(sleeps) <= 0.4 + 1e-9 and 0.39 <= max(sleeps), f"sleeps {sleeps}")


@case
def test_failed_job_raises_job_timeout_in_wait_and_process():
    c = TIGHT.client()
    mesh = c.upload(torus(96, 48))
    job = c.submit(mesh, *SLOW)
    e = raises(lambda: c.wait(job, timeout=30), "wait on a job over --job-timeout")
    expect_problem(e, 504, "job-timeout", "wait on a timed-out job")
    expect(e.job["status"] == "failed" and e.job["result"] is None, e.job)
    e2 = raises(lambda: c.result(e.job), "result of a failed job")
    expect_problem(e2, 504, "job-timeout", "result of a failed job")
    e = raises(lambda: c.process(torus(96, 48), *SLOW), "process over --job-timeout")
    expect_problem(e, 504, "job-timeout", "process over --job-timeout")
    expect(e.job and HEX32.match(e.job["id"]), f"process error: job {e.job}")
    expect(c.job(e.job)["status"] == "failed", "the process job is failed")


@case
def test_token_is_sent_and_a_missing_one_is_unauthorized():
    c = TIGHT.client()
    expect(c.health()["workers"] == 1, "health")
    expect(c.upload(OCTAHEDRON)["vertices"] == 6, "upload with the token")
    e = raises(lambda: Client(TIGHT.url).upload(OCTAHEDRON), "no token")
    expect_problem(e, 401, "unauthorized", "upload without the token")
    e = raises(lambda: Client(TIGHT.url, token="wrong").operations(), "wrong token")
    expect_problem(e, 401, "unauthorized", "operations with a wrong token")


@case
def test_queue_full_429_retry_after_is_honoured():
    c = TIGHT.client()
    mesh = c.upload(torus(96, 48))
    running = c.submit(mesh, "smooth", {"method": "taubin", "iterations": 10000})
    queued = None
    try:
        wait_running(c, running)
        queued = c.submit(mesh, "curvature")
        expect(queued["status"] == "queued", queued)
        expect(c.ready() is False, "ready() with a full queue")
        e = raises(lambda: TIGHT.client(retries=0).submit(mesh, "curvature"), "queue full")
        expect_problem(e, 429, "queue-full", "submit with a full queue")
        expect(e.retry_after is not None and e.retry_after >= 1, f"retry_after {e.retry_after}")
        # with retries: the client sleeps Retry-After, then the queue has room again
        sleeps = []
        r = TIGHT.client(retries=3)
        r.sleep = lambda s: (sleeps.append(s), time.sleep(s))
        threading.Timer(0.3, lambda: (cancel_quietly(c, queued), cancel_quietly(c, running))
                        ).start()
        t0 = time.monotonic()
        job = r.submit(mesh, "curvature")
        took = time.monotonic() - t0
        expect(HEX32.match(job["id"]), job)
        expect(sleeps and sleeps[0] == e.retry_after, f"slept {sleeps}, Retry-After said "
               f"{e.retry_after}")
        expect(took >= e.retry_after - 0.05, f"retried after {took:.2f} s, before the "
               f"Retry-After of {e.retry_after} s")
        expect(r.wait(job, timeout=30)["status"] == "succeeded", "the retried job")
    finally:
        cancel_quietly(c, running)
        if queued:
            cancel_quietly(c, queued)


@case
def test_numpy_arrays_when_numpy_imports():
    c = MAIN.client()
    job = c.wait(c.submit(c.upload(OCTAHEDRON), "curvature"), timeout=30)
    if not meshd_client.HAVE_NUMPY:
        m = c.result(job)
        expect(isinstance(m.vertices, list) and isinstance(m.fields["normal"][0], list),
               "without numpy, nested lists")
        try:
            c.result(job, numpy=True)
        except ImportError:
            raise Skip("numpy is not installed (lists checked; numpy=True raises ImportError)")
        raise Failure("numpy=True without numpy did not raise ImportError")
    import numpy as np
    m = c.result(job)
    expect(isinstance(m.vertices, np.ndarray) and m.vertices.shape == (6, 3) and
           m.vertices.dtype == np.float64, f"vertices {type(m.vertices)}")
    expect(m.faces.shape == (8, 3) and m.faces.dtype.kind == "i", "faces")
    expect(m.fields["normal"].shape == (6, 3) and m.fields["mean_curvature"].shape == (6,),
           "field shapes")
    lists = c.result(job, numpy=False)
    expect(lists.vertices == m.vertices.tolist(), "the same numbers as lists")


# ---- the tests: misbehaving servers ----

@case
def test_short_download_is_an_error_not_a_short_result():
    body = b"ply\nformat binary_little_endian 1.0\n" + b"\0" * 500

    def handler(h):
        if "/data" in h.path:
            answer(h, 200, body, "application/x-ply", length=len(body) + 1000, cut=len(body))
        else:  # /v1/process: the same lie
            answer(h, 200, body, "application/x-ply", length=4096, cut=100,
                   headers=[("X-Meshd-Job", "ab" * 16)])

    s = FakeServer(handler)
    try:
        c = Client(s.url, timeout=5)
        e = raises(lambda: c.result("cd" * 16, "ply"), "short PLY")
        expect(e.type == "urn:meshd:client:incomplete" and e.status is None, e.problem)
        expect(str(len(body)) in e.detail or "ended early" in e.detail, e.detail)
        e = raises(lambda: c.result("cd" * 16, "json"), "short JSON")
        expect(e.slug == "incomplete", e.problem)
        path = os.path.join(TMP, "short.ply")
        e = raises(lambda: c.result("cd" * 16, "ply", out=path), "short out=")
        expect(e.slug == "incomplete", e.problem)
        expect(not os.path.exists(path) and not os.path.exists(path + ".part"),
               "an interrupted download left a file behind")
        e = raises(lambda: c.process(OCTAHEDRON, "curvature", format="ply"), "short process")
        expect(e.slug == "incomplete", e.problem)
    finally:
        s.close()


@case
def test_cut_chunked_download_is_an_error():
    def handler(h):
        h.send_response(200)
        h.send_header("Content-Type", "model/obj")
        h.send_header("Transfer-Encoding", "chunked")
        h.send_header("Connection", "close")
        h.end_headers()
        h.wfile.write(b"10\r\nv 0 0 0\nv 1 0 0\n\r\n20\r\nv 0 1")  # no last chunk
        h.wfile.flush()
        h.close_connection = True
        h.connection.shutdown(socket.SHUT_RDWR)

    s = FakeServer(handler)
    try:
        e = raises(lambda: Client(s.url, timeout=5).result("cd" * 16, "obj"), "cut chunks")
        expect(e.slug == "incomplete", e.problem)
    finally:
        s.close()


@case
def test_503_retry_after_then_success_and_http_date():
    state = {"n": 0}

    def handler(h):
        state["n"] += 1
        if state["n"] == 1:
            answer(h, 503, json.dumps({"type": "urn:meshd:problem:queue-full", "status": 503,
                                       "title": "Job queue is full", "detail": "full"}),
                   "application/problem+json", headers=[("Retry-After", "1")])
        elif state["n"] == 2:
            when = time.strftime("%a, %d %b %Y %H:%M:%S GMT", time.gmtime(time.time() + 2))
            answer(h, 429, json.dumps({"type": "urn:meshd:problem:queue-full", "status": 429,
                                       "title": "Job queue is full", "detail": "full"}),
                   "application/problem+json", headers=[("Retry-After", when)])
        else:
            answer(h, 202, fake_job("queued"), headers=[("Location", "/v1/jobs/" + "ab" * 16)])

    s = FakeServer(handler)
    try:
        sleeps = []
        c = Client(s.url, timeout=5)
        c.sleep = sleeps.append  # no real sleeping: check what it would have waited
        job = c.submit("cd" * 16, "curvature")
        expect(job["status"] == "queued" and state["n"] == 3, f"{state} {job}")
        expect(sleeps[0] == 1.0, f"Retry-After: 1 -> slept {sleeps}")
        expect(0.5 < sleeps[1] <= 2.0, f"Retry-After as an HTTP date 2 s ahead -> {sleeps}")
        state["n"] = 0
        c.retries = 1
        c.sleep = lambda _: None
        state["n"] = 1  # next answer is the HTTP-date 429, then success: one retry is enough
        expect(c.submit("cd" * 16, "curvature")["status"] == "queued", "one retry")
        state["n"] = 0
        c.retries = 0
        e = raises(lambda: c.submit("cd" * 16, "curvature"), "no retries")
        expect(e.status == 503 and e.retry_after == 1.0 and e.slug == "queue-full", e.problem)
    finally:
        s.close()


@case
def test_wait_honours_retry_after_on_job_polls():
    state = {"n": 0}

    def handler(h):
        state["n"] += 1
        if state["n"] < 3:
            answer(h, 200, fake_job("running"), headers=[("Retry-After", "0.5")])
        else:
            answer(h, 200, fake_job("failed", error={
                "type": "urn:meshd:problem:unprocessable-mesh", "status": 422,
                "title": "The operation cannot process this mesh", "detail": "no faces left"}))

    s = FakeServer(handler)
    try:
        c = Client(s.url, timeout=5)
        sleeps = []
        c.sleep = sleeps.append
        e = raises(lambda: c.wait("ab" * 16, stream=False), "failed job")
        expect(sleeps == [0.5, 0.5], f"Retry-After 0.5 on polls -> slept {sleeps}")
        expect_problem(e, 422, "unprocessable-mesh", "wait on a failed job")
        expect(e.job["status"] == "failed", e.job)
    finally:
        s.close()


@case
def test_non_problem_error_and_no_daemon_are_meshd_errors():
    s = FakeServer(lambda h: answer(h, 502, "<html>bad gateway</html>", "text/html"))
    try:
        e = raises(lambda: Client(s.url, timeout=5).health(), "502 HTML")
        expect(e.status == 502 and e.slug == "http-error" and "bad gateway" in e.detail,
               e.problem)
    finally:
        s.close()
    e = raises(lambda: Client(f"http://127.0.0.1:{free_port()}", timeout=2).health(),
               "nothing listening")
    expect(e.slug == "connection" and e.status is None, e.problem)


# ---- the command line ----

def cli(*args, url=None, stdin=None, token=None):
    """The command line: installed, the meshd-client console script beside this Python;
    else python3 -m meshd_client from the checkout."""
    env = dict(os.environ)
    env.pop("MESHD_TOKEN", None)
    if token:
        env["MESHD_TOKEN"] = token
    if INSTALLED:
        command = [os.path.join(os.path.dirname(sys.executable), "meshd-client")]
    else:
        env["PYTHONPATH"] = os.path.dirname(HERE)
        command = [sys.executable, "-m", "meshd_client"]
    p = subprocess.run([*command, "--url", url or MAIN.url, *args],
                       input=stdin, capture_output=True, timeout=120, env=env)
    return p.returncode, p.stdout.decode(errors="replace"), p.stderr.decode(errors="replace")


@case
def test_the_package_under_test_is_the_installed_one_when_asked():
    where = os.path.dirname(meshd_client.__file__)
    if not INSTALLED:
        raise Skip("the checkout's copy (tests/run.sh tests the pip-installed package)")
    expect("site-packages" in where and not where.startswith(os.path.dirname(HERE)),
           f"meshd_client imported from {where}, not from the installed package")
    code, out, _ = cli("--help")
    expect(code == 0 and out.startswith("usage: meshd-client"), f"meshd-client --help: {code} {out[:80]!r}")


@case
def test_cli_process_and_step_by_step():
    MAIN.start()
    src = os.path.join(TMP, "cli-in.obj")
    with open(src, "wb") as f:
        f.write(OCTAHEDRON)
    out = os.path.join(TMP, "cli-out.ply")
    rc, so, se = cli("process", "curvature", src, out, "-p", "method=cotan")
    expect(rc == 0, f"process: rc {rc}, {se}")
    stats = json.loads(so)
    expect(stats["method"] == "cotan" and abs(stats["gauss_bonnet_sum"] - 4 * math.pi) < 1e-9,
           stats)
    expect(open(out, "rb").read().startswith(b"ply\n"), "the PLY file")
    rc, so, se = cli("process", "curvature", src, "-", "--format", "obj")
    expect(rc == 0 and so.count("\nvn ") == 6, f"process to stdout: {rc} {se} {so[:80]}")
    rc, so, se = cli("process", "curvature", src, out, "-p", "fit_rings=9")
    expect(rc == 2 and "Invalid parameter" in se and "fit_rings = 9" in se, f"{rc} {se}")
    rc, so, se = cli("upload", src)
    mesh = json.loads(so)["id"]
    rc, so, se = cli("submit", mesh, "smooth", "-p", "method=taubin", "-p", "iterations=2",
                     "-p", "fix_boundary=false")
    job = json.loads(so)
    expect(rc == 0 and job["params"]["iterations"] == 2 and
           job["params"]["fix_boundary"] is False, f"submit: {rc} {se} {so}")
    rc, so, se = cli("wait", job["id"], "--timeout", "30")
    expect(rc == 0 and json.loads(so)["status"] == "succeeded", f"wait: {rc} {se}")
    rc, so, se = cli("result", "--job", job["id"])
    expect(rc == 0 and json.loads(so)["vertex_count"] == 6, f"result --job: {rc} {se}")
    rc, so, se = cli("result", mesh, "--format", "obj")
    expect(rc == 0 and so.count("\nf ") == 8, f"result MESH --format obj: {rc} {se} {so[:80]}")


@case
def test_cli_canceled_job_exits_4():
    c = MAIN.client()
    job = c.submit(c.upload(torus(96, 48)), *SLOW)
    try:
        wait_running(c, job)
        rc, so, se = cli("cancel", job["id"])
        expect(rc == 0 and json.loads(so)["id"] == job["id"], f"cancel: {rc} {se}")
        rc, so, se = cli("wait", job["id"], "--timeout", "20")
        expect(rc == 4 and "Job was canceled" in se, f"wait on a canceled job: rc {rc}, {se}")
    finally:
        cancel_quietly(c, job)
    rc, so, se = cli("health", url=f"http://127.0.0.1:{free_port()}")
    expect(rc == 5 and "No answer" in se, f"no daemon: rc {rc} {se}")


# ---- runner ----

def main():
    if not os.access(MESHD, os.X_OK):
        print(f"{MESHD} is not an executable (build it, or pass its path)")
        print("python-client: 0 passed, 1 failed, 0 skipped")
        return 1
    passed = failed = skipped = 0
    for t in TESTS:
        if FILTERS and not any(f in t.__name__ for f in FILTERS):
            continue
        t0 = time.monotonic()
        try:
            t()
            passed += 1
            print(f"ok    {t.__name__} ({time.monotonic() - t0:.2f}s)")
        except Skip as e:
            skipped += 1
            print(f"skip  {t.__name__}: {e}")
        except Exception as e:  # noqa: BLE001 - report and go on
            failed += 1
            print(f"FAIL  {t.__name__}: {type(e).__name__}: {e}")
            if not isinstance(e, Failure):
                traceback.print_exc(file=sys.stdout)
    for d in (MAIN, TIGHT):
        for p in d.stop():
            failed += 1
            print(f"FAIL  {p}")
    print(f"python-client: {passed} passed, {failed} failed, {skipped} skipped")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
