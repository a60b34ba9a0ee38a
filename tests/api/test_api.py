#!/usr/bin/env python3
"""API tests: real `meshd serve` daemons on free loopback ports, checked against
docs/http.md (the contract), proto/problems.json and, when tests/api/schema.py exists,
proto/openapi.yaml.

Usage: python3 tests/api/test_api.py build/meshd [-k SUBSTRING]...
Tests that need ../shared/meshes skip when it is absent. Each group of tests runs against
its own daemon with the flags it needs; after every test the daemon must still answer
/v1/health, and each daemon must exit 0 on SIGTERM with no sanitizer report on stderr.
Every response a test gets through the client is also checked against proto/openapi.yaml
(tests/api/schema.py); mismatches are reported at the end as one "schema/METHOD ROUTE ->
STATUS" failure per route and status, so a schema gap does not hide behind other tests.
Prints one closing line "api: N passed, N failed, N skipped"; exits 1 on any failure.
Stdlib only; the whole run takes about a minute (a sanitizer build a little more).

Environment: MESHD_SHARED_MESHES (default ../shared/meshes), MESHD_API_FAN and
MESHD_API_FAN_SMALL (ring sizes of the slow-job meshes; by default sized from one timed
run so the slow jobs take ~5 s and ~1 s), MESHD_API_KEEP_TMP=1 keeps the daemons' stderr.
"""
import atexit
import datetime
import json
import os
import random
import re
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
import traceback

sys.dont_write_bytecode = True  # no __pycache__ in the source tree
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from api_harness import (HEX32, RFC3339_MS, ROOT, SCHEMA, TMP, Daemon, Failure,  # noqa
                         Skip, dict_diff, expect, expect_problem, expect_problem_object,
                         free_port, metric, metrics_samples, poll_job, raw_connect,
                         read_response, rst_close, send_all_tolerant)
import api_meshes as M  # noqa: E402
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "messy"))
import messy_meshes  # noqa: E402

MESHD = os.path.abspath(sys.argv[1] if len(sys.argv) > 1 and not sys.argv[1].startswith("-")
                        else os.path.join(ROOT, "build", "meshd"))
SHARED = os.environ.get("MESHD_SHARED_MESHES", os.path.join(ROOT, "..", "shared", "meshes"))
# The slow jobs run curvature (method=fit, fit_rings=4) on a double fan (api_meshes.fan):
# sized at the start so that the long one takes about 5 s and the small one about 1 s on
# this machine and build (a sanitizer build is several times slower); env overrides.
LONG_JOB_S, SMALL_JOB_S = 5.0, 1.0
CANCEL_WITHIN_S = 2.0     # a running job must reach `canceled` this soon after DELETE, or
                          # within half the time it had left (cancel_bound: a loaded machine)
SLOW_CLIENT_BUDGET_S = 45  # how long a slow client keeps trickling
SLOW_CLIENT_CUT_S = 30     # http.md: cut 20 s after the connection began waiting (+ margin)
FILTERS = [a for i, a in enumerate(sys.argv) if i > 0 and sys.argv[i - 1] == "-k"]
# a sanitizer build (make test SAN=1) allocates through ASan, not glibc's malloc
with open(MESHD, "rb") as _f:
    SANITIZED = b"__asan_init" in _f.read()

FACT_KEYS = ["vertices", "faces", "edges", "components", "boundary_loops", "nonmanifold_edges",
             "nonmanifold_vertices", "euler_characteristic", "genus", "orientable",
             "degenerate_faces", "unreferenced_vertices", "polygons_triangulated",
             "dropped_faces", "has_texcoords", "bbox_min", "bbox_max", "id", "format", "bytes",
             "fields", "created_at", "expires_at", "source_job"]
JOB_KEYS = ["id", "status", "operation", "mesh", "params", "progress", "stage", "created_at",
            "started_at", "finished_at", "error", "result"]
FINAL = ("succeeded", "failed", "canceled")
EXPOSED = {"location", "retry-after", "etag", "x-meshd-job"}

_cache = {}


def cached(key, make):
    if key not in _cache:
        _cache[key] = make()
    return _cache[key]


def fan_sizes():
    """(long, small) fan ring sizes from one timed 20000-vertex run of `meshd process`."""
    def make():
        n = 20000
        src = os.path.join(TMP, "fan-calibrate.obj")
        with open(src, "wb") as f:
            f.write(M.fan(n))
        p = subprocess.run([MESHD, "process", "curvature", src, os.path.join(TMP, "cal.ply"),
                            "--param", "method=fit", "--param", "fit_rings=4"],
                           capture_output=True, timeout=120)
        try:
            per_vertex = json.loads(p.stdout)["time_curvature_s"] / n
        except (ValueError, KeyError):
            per_vertex = 5.0 / 300000
        long_n = int(os.environ.get("MESHD_API_FAN", 0)) or \
            int(min(300000, max(40000, LONG_JOB_S / per_vertex)))
        small_n = int(os.environ.get("MESHD_API_FAN_SMALL", 0)) or \
            int(min(60000, max(10000, SMALL_JOB_S / per_vertex)))
        print(f"      fan sizes: {long_n} and {small_n} ring vertices "
              f"({per_vertex * 1e6:.1f} us per vertex)")
        return long_n, small_n
    return cached("fan_sizes", make)


def fan():
    n = fan_sizes()[0]
    return cached(("fan", n), lambda: M.fan(n))


def fan_small():
    n = fan_sizes()[1]
    return cached(("fan", n), lambda: M.fan(n))


def ops_table():
    def make():
        p = subprocess.run([MESHD, "ops", "--json"], capture_output=True, timeout=30)
        expect(p.returncode == 0, f"meshd ops --json: rc {p.returncode} {p.stderr!r}")
        return json.loads(p.stdout)
    return cached("ops", make)


def op_spec(name):
    for op in ops_table()["operations"]:
        if op["name"] == name:
            return op
    raise Skip(f"operation {name} is not in `meshd ops --json`")


def shared(name):
    path = os.path.join(SHARED, name)
    if not os.path.exists(path):
        raise Skip(f"{path} not found (../shared/meshes is absent)")
    with open(path, "rb") as f:
        return f.read()


def cancel_bound(job):
    """How soon after DELETE a running job must be canceled: CANCEL_WITHIN_S, or half of
    what its progress says it had left when that is longer (a loaded or sanitizer build
    runs it slower; a job that ignored the cancel would take all of it)."""
    p = job.get("progress") or 0
    if not job.get("started_at") or not 0 < p < 1:
        return CANCEL_WITHIN_S
    elapsed = time.time() - ts(job["started_at"])
    return max(CANCEL_WITHIN_S, 0.5 * elapsed * (1 - p) / p)


def ts(s):
    expect(isinstance(s, str) and RFC3339_MS.match(s), f"timestamp {s!r} is not RFC 3339 UTC "
           "with milliseconds (2026-12-12T20:05:00.123Z)")
    return datetime.datetime.strptime(s, "%Y-%m-%dT%H:%M:%S.%fZ").replace(
        tzinfo=datetime.timezone.utc).timestamp()


def random_id():
    return "%032x" % random.getrandbits(128)


# ---- requests used by many tests ----

def upload(c, body, ctype="model/obj", where="upload"):
    r = c.post("/v1/meshes", body, ctype)  # ctype None: no Content-Type header
    expect(r.status == 201, f"{where}: want 201; got {r.brief()}")
    facts = r.json
    expect(HEX32.match(str(facts.get("id"))), f"{where}: id {facts.get('id')!r} is not 32 hex")
    expect(r.header("Location") == f"/v1/meshes/{facts['id']}",
           f"{where}: Location {r.header('Location')!r}")
    return facts


def submit(c, mesh, params=None, operation="curvature", where="submit"):
    body = {"mesh": mesh, "operation": operation}
    if params is not None:
        body["params"] = params
    r = c.post_json("/v1/jobs", body)
    expect(r.status == 202, f"{where}: want 202; got {r.brief()}")
    job = r.json
    expect(HEX32.match(str(job.get("id"))), f"{where}: job id {job.get('id')!r}")
    expect(r.header("Location") == f"/v1/jobs/{job['id']}", f"{where}: Location "
           f"{r.header('Location')!r}")
    return job


def run_job(c, mesh, params=None, timeout=60):
    job = submit(c, mesh, params)
    return poll_job(c, job["id"], timeout=timeout)


def wait_status(c, job_id, statuses, timeout=20):
    return poll_job(c, job_id, until=statuses, timeout=timeout, interval=0.02)


def health(c):
    r = c.health()
    expect(r.status == 200, f"health: {r.brief()}")
    return r.json


def wait_until(cond, timeout, interval=0.05, what="condition"):
    deadline = time.monotonic() + timeout
    while True:
        v = cond()
        if v:
            return v
        if time.monotonic() > deadline:
            raise Failure(f"{what} not reached within {timeout}s")
        time.sleep(interval)


# ---- the runner ----

class Group:
    def __init__(self, name, args=(), env=None, token=None, own=False, setup=None):
        self.name, self.args, self.env, self.token = name, list(args), env, token
        self.own, self.setup = own, setup
        self.tests = []


GROUPS = []
DAEMONS = []
CTX = {}


def group(name, **kw):
    g = Group(name, **kw)
    GROUPS.append(g)
    return g


def case(g):
    def deco(fn):
        g.tests.append(fn)
        return fn
    return deco


def spawn(name, args=(), env=None, token=None, data_dir=None, start=True, listen=None):
    d = Daemon(MESHD, name, args, env=env, token=token, data_dir=data_dir, env_port=listen)
    DAEMONS.append(d)
    return d.start() if start else d


def fresh_data_dir(tag):
    """A fresh directory under TMP for a daemon's --data-dir (kept across its restarts)."""
    path = os.path.join(TMP, tag)
    os.makedirs(path, exist_ok=True)
    return path


@atexit.register
def _kill_leftovers():  # runs before api_harness removes TMP (atexit is last in, first out)
    for d in DAEMONS:
        try:
            d.kill()
        except Exception:
            pass


def stop_clean(d, where="daemon", expect_running=True):
    problems = d.stop(expect_running=expect_running)
    expect(not problems, f"{where}: " + "; ".join(problems))


# ================================================================================
# basic: one daemon with default-ish flags
# ================================================================================

BASIC = group("basic", args=["--workers", "2", "--queue", "16", "--max-upload-mb", "64"])


@case(BASIC)
def test_health_reports_version_workers_and_queue(d):
    r = d.client.health()
    expect(r.status == 200 and r.media_type == "application/json", r.brief())
    h = r.json
    for k in ["status", "version", "workers", "queue_depth", "queue_capacity", "jobs_running",
              "meshes_stored", "bytes_stored", "uptime_s", "draining"]:
        expect(k in h, f"health has no {k!r}: {h}")
    expect(h["status"] == "ok" and h["draining"] is False, h)
    expect(h["workers"] == 2 and h["queue_capacity"] == 16, f"--workers 2 --queue 16: {h}")
    expect(h["queue_depth"] == 0 and h["jobs_running"] == 0, h)
    out = subprocess.run([MESHD, "version"], capture_output=True, text=True).stdout.split()
    expect(len(out) > 1 and h["version"] == out[1], f"version {h['version']!r} vs `meshd "
           f"version` {out}")
    expect(isinstance(h["uptime_s"], (int, float)) and h["uptime_s"] >= 0, h)
    expect(r.header("Cache-Control") == "no-store", f"Cache-Control {r.header('Cache-Control')!r}")


@case(BASIC)
def test_ready_is_200_true_when_idle(d):
    r = d.client.get("/v1/ready")
    expect(r.status == 200 and r.json == {"ready": True}, r.brief())


@case(BASIC)
def test_operations_equal_meshd_ops_json(d):
    r = d.client.get("/v1/operations")
    expect(r.status == 200 and r.media_type == "application/json", r.brief())
    expect(r.json == ops_table(), "GET /v1/operations differs from `meshd ops --json`:\n"
           f"{json.dumps(r.json)[:600]}\nvs\n{json.dumps(ops_table())[:600]}")


@case(BASIC)
def test_upload_obj_is_201_with_location_and_facts(d):
    body = M.OCTAHEDRON.encode()
    facts = upload(d.client, body)
    missing = [k for k in FACT_KEYS if k not in facts]
    expect(not missing, f"upload response lacks {missing}: {facts}")
    want = {"vertices": 6, "faces": 8, "edges": 12, "components": 1, "boundary_loops": 0,
            "nonmanifold_edges": 0, "nonmanifold_vertices": 0, "euler_characteristic": 2,
            "genus": 0, "degenerate_faces": 0, "unreferenced_vertices": 0,
            "polygons_triangulated": 0, "format": "obj", "bytes": len(body), "fields": [],
            "source_job": None, "has_texcoords": False, "orientable": True}
    bad = {k: (facts.get(k), v) for k, v in want.items() if facts.get(k) != v}
    expect(not bad, f"facts (got, want): {bad}")
    expect(facts["bbox_min"] == [-1, -1, -1] and facts["bbox_max"] == [1, 1, 1], facts)
    expect(ts(facts["expires_at"]) > ts(facts["created_at"]), facts)
    r = d.client.get(f"/v1/meshes/{facts['id']}")
    expect(r.status == 200, f"GET facts again: {r.brief()}")
    diff = {k: v for k, v in dict_diff(r.json, facts).items() if k != "expires_at"}
    expect(not diff, f"GET facts differ from the upload response (GET, upload): {diff}")
    expect(r.header("Cache-Control") == "no-store", r.header("Cache-Control"))


@case(BASIC)
def test_upload_media_types_and_sniffing(d):
    c = d.client
    obj = M.OCTAHEDRON.encode()
    for ctype in ["model/obj", "text/plain", "text/plain; charset=utf-8",
                  "application/octet-stream", "application/x-www-form-urlencoded", None]:
        f = upload(c, obj, ctype, where=ctype)
        expect(f["format"] == "obj" and f["vertices"] == 6, f"{ctype}: {f}")


@case(BASIC)
def test_upload_ply_binary_and_its_round_trips(d):
    c = d.client
    ply = M.ply_binary(M.OCTAHEDRON_V, M.OCTAHEDRON_F)
    r = c.post("/v1/meshes", ply, "application/x-ply")
    if r.status == 415:
        expect_problem(r, 415, "unsupported-media-type", where="PLY before its reader lands")
        r = c.post("/v1/meshes", ply, "application/octet-stream")
        expect_problem(r, 415, "unsupported-media-type", where="sniffed PLY")
        raise Skip("application/x-ply is 415 until the PLY reader lands (http.md)")
    for ctype in ["application/x-ply", "application/octet-stream"]:
        f = upload(c, ply, ctype, where=f"binary PLY as {ctype}")
        expect(f["format"] == "ply" and f["vertices"] == 6 and f["faces"] == 8, f"{ctype}: {f}")
    r = c.get(f"/v1/meshes/{f['id']}/data")
    expect(r.status == 200 and r.media_type == "application/x-ply",
           f"default data format of a PLY upload: {r.brief()[:120]}")
    r = c.post("/v1/process?operation=curvature", ply, "application/x-ply")
    expect(r.status == 200 and r.media_type == "application/x-ply",
           f"/v1/process default format of a PLY upload: {r.brief()[:200]}")
    expect(M.ply_element_count(M.ply_header(r.body) or [], "vertex") == 6, r.body[:300])
    r = c.post("/v1/meshes", b"ply\nformat binary_little_endian 1.0\nelement vertex 3\n",
               "application/x-ply")
    expect_problem(r, 400, "invalid-mesh", where="truncated PLY header")


@case(BASIC)
def test_smooth_every_method_through_process_and_jobs(d):
    op_spec("smooth")
    c = d.client
    mesh = upload(c, M.icosphere(2))["id"]
    for method in ["laplacian", "taubin", "implicit", "lmo"]:
        r = c.post(f"/v1/process?operation=smooth&format=json&method={method}&iterations=2",
                   M.icosphere(2), "model/obj")
        expect(r.status == 200, f"process smooth {method}: {r.brief()[:300]}")
        out = r.json
        disp = out["fields"]["displacement"]
        expect(disp["dims"] == 3 and len(disp["data"]) == 3 * out["vertex_count"], f"{method}: {disp['dims']}")
        expect(all(x is not None for x in disp["data"]), f"{method}: null (NaN) displacement")
        expect(out["stats"]["method"] == method and out["stats"]["iterations_run"] == 2, out["stats"])
        job = poll_job(c, submit(c, mesh, {"method": method, "iterations": 1}, operation="smooth")["id"])
        expect(job["status"] == "succeeded", f"job smooth {method}: {job}")
        expect("displacement" in job["result"]["fields"], job["result"])
    r = c.post_json("/v1/jobs", {"mesh": mesh, "operation": "smooth",
                                 "params": {"method": "taubin", "mu": -0.1}})
    expect_problem(r, 400, "invalid-parameter", where="taubin with mu > -lambda")
    expect(r.json.get("param") == "mu", r.json)


@case(BASIC)
def test_parameterize_every_method_on_the_disks_and_cut_on_closed(d):
    op_spec("parameterize")
    c = d.client
    # the disks, and two meshes of several parts with non-manifold spots (an atlas of charts)
    for name in ["camelhead.obj", "face.obj", "camel_b.obj", "alligator.obj", "woody.obj",
                 "suzanne.obj", "beast.obj"]:
        mesh = upload(c, shared(name), where=name)["id"]
        for method in ["tutte", "shape_preserving", "mean_value", "harmonic", "lscm"]:
            job = poll_job(c, submit(c, mesh, {"method": method}, operation="parameterize",
                                     where=f"{name} {method}")["id"], timeout=120)
            expect(job["status"] == "succeeded", f"{name} {method}: {job['status']} {job['error']}")
            st = job["result"]["stats"]
            # one-to-one: charts that fold or overlap are split
            expect(st["flipped_triangles"] == 0 and st["boundary_overlaps"] == 0,
                   f"{name} {method}: {st['flipped_triangles']} flips, {st['boundary_overlaps']} overlaps")
            expect(st["charts"] >= st["pieces"] >= 1 and 0 < st["packing_efficiency"] <= 1, st)
            if name in ("suzanne.obj", "beast.obj"):
                expect(st["pieces"] > 1 and st["nonmanifold_vertex_copies"] > 0, f"{name}: {st}")
            expect(sorted(job["result"]["fields"]) ==
                   ["angle_distortion", "area_distortion", "chart", "source_vertex", "uv"], job["result"])
    # a closed mesh is cut (one-shot process, OBJ out: uv as vt), or refused with cut=none
    r = c.post("/v1/process?operation=parameterize&format=obj", shared("spot.obj"), "model/obj")
    expect(r.status == 200, f"process spot: {r.brief()[:300]}")
    lines = r.body.decode().splitlines()
    nv = sum(1 for l in lines if l.startswith("v "))
    nt = sum(1 for l in lines if l.startswith("vt "))
    expect(nv == nt and nv > 2930, f"spot cut: {nv} v, {nt} vt")
    r = c.post("/v1/process?operation=parameterize&cut=none", shared("spot.obj"), "model/obj")
    expect_problem(r, 422, "unprocessable-mesh", where="spot cut=none")
    expect("genus 0" in r.json["detail"] and "0 boundary loops" in r.json["detail"], r.json)


@case(BASIC)
def test_parameterize_and_remesh_take_meshes_of_several_parts_and_non_manifold_spots(d):
    # generated (tests/messy): four parts with a tiny lone triangle, and a box with a fin
    c = d.client
    for name in ["parts", "fin", "pinched"]:
        body = messy_meshes.obj(*messy_meshes.MESHES[name]()).encode()
        r = c.post("/v1/process?operation=parameterize&format=json", body, "model/obj")
        expect(r.status == 200, f"parameterize {name}: {r.brief()[:300]}")
        res = r.json
        st = res["stats"]
        expect(st["flipped_triangles"] == 0 and st["boundary_overlaps"] == 0 and st["charts"] >= 2, st)
        uv = res["fields"]["uv"]["data"]
        expect(min(uv) >= 0 and max(uv) <= 1, f"{name}: uv outside the square")
        r = c.post("/v1/process?operation=remesh&format=json&target_vertices=3000", body, "model/obj")
        expect(r.status == 200, f"remesh {name}: {r.brief()[:300]}")
        st = r.json["stats"]
        expect(st["pieces"] >= 1 and st["min_angle_deg"] >= 15, f"remesh {name}: {st}")
        if name == "parts":
            expect(st["pieces"] == 4 and st["pieces_kept"] == 1, f"remesh parts: {st}")


@case(BASIC)
def test_smooth_every_method_on_every_shared_mesh(d):
    op_spec("smooth")
    names = ["stanford-bunny.obj", "armadillo.obj", "spot.obj", "bumpy-cube.obj", "fandisk.obj",
             "fertility.obj", "camelhead.obj", "face.obj", "camel_b.obj", "alligator.obj",
             "woody.obj", "beast.obj", "suzanne.obj"]
    bodies = {n: shared(n) for n in names}
    c = d.client
    for name, body in bodies.items():
        mesh = upload(c, body, where=name)["id"]
        for method in ["laplacian", "taubin", "implicit", "lmo"]:
            job = poll_job(c, submit(c, mesh, {"method": method, "iterations": 1},
                                     operation="smooth", where=f"{name} {method}")["id"], timeout=120)
            expect(job["status"] == "succeeded", f"{name} {method}: {job['status']} {job['error']}")
            st = job["result"]["stats"]
            expect(st["volume_after"] is not None and st["displacement_max_relative"] is not None,
                   f"{name} {method}: {st}")


@case(BASIC)
def test_default_smooth_copes_where_the_cotan_system_fails(d):
    # beast and suzanne: after a few implicit cotan steps the cotan system of the moved mesh
    # is no longer positive definite; the job still succeeds, with the robust operator, and
    # its stats say from which step
    op_spec("smooth")
    c = d.client
    for name in ["beast.obj", "suzanne.obj"]:
        mesh = upload(c, shared(name), where=name)["id"]
        job = poll_job(c, submit(c, mesh, {}, operation="smooth", where=name)["id"], timeout=120)
        expect(job["status"] == "succeeded", f"{name} default smooth: {job['status']} {job['error']}")
        st = job["result"]["stats"]
        expect(st["iterations_run"] == 5, f"{name}: {st['iterations_run']} steps")
        expect("robust from step" in st["laplacian"], f"{name}: laplacian {st['laplacian']!r}")
    mesh = upload(c, shared("suzanne.obj"))["id"]
    job = poll_job(c, submit(c, mesh, {"method": "taubin", "weights": "robust", "iterations": 2},
                             operation="smooth")["id"], timeout=120)
    expect(job["status"] == "succeeded", f"suzanne taubin robust: {job['status']} {job['error']}")
    r = c.post_json("/v1/jobs", {"mesh": mesh, "operation": "smooth",
                                 "params": {"method": "lmo", "weights": "robust"}})
    expect_problem(r, 400, "invalid-parameter", where="lmo with robust weights")
    expect(r.json.get("param") == "weights", f"lmo robust: {r.json}")


def parse_events(text):
    """The events of a text/event-stream: [(name, data as JSON, id)], comments skipped."""
    events = []
    for block in text.split("\n\n"):
        ev = {}
        for line in block.split("\n"):
            if not line or line.startswith(":"):
                continue
            k, _, v = line.partition(":")
            ev[k] = v[1:] if v.startswith(" ") else v
        if "event" in ev:
            events.append((ev["event"], json.loads(ev["data"]), int(ev.get("id", 0))))
    return events


def open_events(c, job_id, timeout=120):
    """GET /v1/jobs/{id}/events as a live response (the caller reads and closes it)."""
    import http.client
    conn = http.client.HTTPConnection(c.host, c.port, timeout=timeout)
    conn.request("GET", f"/v1/jobs/{job_id}/events",
                 headers={"Authorization": f"Bearer {c.token}"} if c.token else {})
    return conn, conn.getresponse()


@case(BASIC)
def test_job_events_stream_progress_then_the_job(d):
    c = d.client
    mesh = upload(c, M.icosphere(5))["id"]
    job = submit(c, mesh, {"method": "taubin", "iterations": 1500}, operation="smooth")
    conn, r = open_events(c, job["id"])
    try:
        expect(r.status == 200, f"events: {r.status}")
        expect(r.getheader("Content-Type") == "text/event-stream", r.getheader("Content-Type"))
        expect(r.getheader("Cache-Control") == "no-store", r.getheader("Cache-Control"))
        first = b""
        while not first.endswith(b"\n\n"):
            line = r.readline()
            expect(line, "the stream ended before its first event")
            first += line
        # the first event comes while the job is still going, not all at its end
        now = c.get(f"/v1/jobs/{job['id']}").json
        expect(now["status"] in ("queued", "running"), f"the job had {now['status']} by the first event")
        rest = r.read()  # the stream closes after the end event
    finally:
        conn.close()
    text = (first + rest).decode()
    expect(text.startswith("retry: 2000\n"), text[:80])
    events = parse_events(text)
    names = [e[0] for e in events]
    expect(names[-1] == "end" and set(names[:-1]) == {"progress"}, f"events: {names}")
    expect([e[2] for e in events] == list(range(1, len(events) + 1)), "ids 1, 2, ...")
    progress = [e[1] for e in events[:-1]]
    order = {"queued": 0, "running": 1, "succeeded": 2}
    expect(all(p["id"] == job["id"] for p in progress), "every event names the job")
    expect(all(order[a["status"]] <= order[b["status"]] and
               (a["status"] != b["status"] or a["progress"] <= b["progress"])
               for a, b in zip(progress, progress[1:])), f"in order: {progress}")
    running = [p for p in progress if p["status"] == "running"]
    expect(len(running) >= 5, f"{len(running)} progress events while running (one per hundredth)")
    expect(progress[-1]["status"] == "succeeded" and progress[-1]["progress"] == 1, progress[-1])
    final = events[-1][1]
    got = c.get(f"/v1/jobs/{job['id']}").json
    expect(final == got, f"the end event is the job: {final} against {got}")


@case(BASIC)
def test_job_events_of_an_ended_job_and_unknown_ones(d):
    c = d.client
    mesh = upload(c, M.icosphere(2))["id"]
    job = run_job(c, mesh)
    r = c.get(f"/v1/jobs/{job['id']}/events", timeout=30)
    expect(r.status == 200, r.brief())
    events = parse_events(r.body.decode())
    expect([e[0] for e in events] == ["progress", "end"], f"events: {events}")
    expect(events[0][1]["status"] == "succeeded" and events[1][1] == job, events)
    # an EventSource comes back after the stream closed: 204 tells it to stop
    r = c.get(f"/v1/jobs/{job['id']}/events", headers={"Last-Event-ID": "2"})
    expect(r.status == 204 and not r.body, f"a reconnect to an ended job: {r.brief()}")
    expect_problem(c.get(f"/v1/jobs/{random_id()}/events"), 404, "not-found")


@case(BASIC)
def test_idempotency_key_replays_the_first_success(d):
    c = d.client
    key = {"Idempotency-Key": f"upload-{random_id()}"}
    body = M.icosphere(2)
    r1 = c.post("/v1/meshes", body, "model/obj", headers=key)
    r2 = c.post("/v1/meshes", body, "model/obj", headers=key)
    expect(r1.status == 201 and r2.status == 201, f"{r1.brief()} / {r2.brief()}")
    expect(r1.header("Idempotent-Replayed") is None and r2.header("Idempotent-Replayed") == "true",
           "the retry says it is a replay")
    expect(r2.body == r1.body and r2.header("Location") == r1.header("Location"), "the same mesh, the same answer")
    meshes_before = health(c)["meshes_stored"]
    r3 = c.post("/v1/meshes", M.icosphere(3), "model/obj", headers=key)
    expect_problem(r3, 422, "idempotency-key-reused", where="another body under the key")
    expect(health(c)["meshes_stored"] == meshes_before, "the refused request stored nothing")
    mesh = r1.json["id"]

    # a job: the same job id twice; the same key on another route is another request
    jkey = {"Idempotency-Key": f"job-{random_id()}"}
    j1 = c.post_json("/v1/jobs", {"mesh": mesh, "operation": "curvature"}, headers=jkey)
    j2 = c.post_json("/v1/jobs", {"mesh": mesh, "operation": "curvature"}, headers=jkey)
    expect(j1.status == 202 and j2.status == 202 and j1.json["id"] == j2.json["id"],
           f"one job: {j1.brief()} / {j2.brief()}")
    expect(j2.header("Location") == f"/v1/jobs/{j1.json['id']}", j2.header("Location"))
    expect_problem(c.post_json("/v1/jobs", {"mesh": mesh, "operation": "smooth"}, headers=jkey), 422,
                   "idempotency-key-reused", where="another job under the key")
    expect_problem(c.post("/v1/meshes", body, "model/obj", headers=jkey), 422, "idempotency-key-reused",
                   where="the key on another route")
    poll_job(c, j1.json["id"])

    # /v1/process: the retry gets the first job's result, in the asked format
    pkey = {"Idempotency-Key": f"process-{random_id()}"}
    p1 = c.post("/v1/process?operation=curvature&format=ply", body, "model/obj", headers=pkey)
    p2 = c.post("/v1/process?operation=curvature&format=ply", body, "model/obj", headers=pkey)
    expect(p1.status == 200 and p2.status == 200, f"{p1.brief()} / {p2.brief()}")
    expect(p2.header("X-Meshd-Job") == p1.header("X-Meshd-Job") and p2.body == p1.body,
           "the same job and the same result")
    expect(p2.header("Idempotent-Replayed") == "true", "the retry says it is a replay")
    expect_problem(c.post("/v1/process?operation=curvature&format=obj", body, "model/obj", headers=pkey), 422,
                   "idempotency-key-reused", where="another query under the key")


@case(BASIC)
def test_idempotency_key_is_freed_by_a_failure_and_checked(d):
    c = d.client
    key = {"Idempotency-Key": f"bad-{random_id()}"}
    expect_problem(c.post("/v1/meshes", b"v 0 0 0\nf 1 2 3\n", "model/obj", headers=key), 400, "invalid-mesh",
                   where="a refused upload")
    r = c.post("/v1/meshes", M.icosphere(1), "model/obj", headers=key)
    expect(r.status == 201 and r.header("Idempotent-Replayed") is None,
           f"after a failure the key takes a new request: {r.brief()}")
    for bad in ("", "x" * 256, "with space", "caf\u00e9"):
        expect_problem(c.post("/v1/meshes", M.icosphere(1), "model/obj",
                              headers={"Idempotency-Key": bad.encode("utf-8").decode("latin-1")}),
                       400, "bad-request", where=f"Idempotency-Key {bad[:12]!r}")


@case(BASIC)
def test_long_taubin_run_is_canceled_promptly(d):
    op_spec("smooth")
    c = d.client
    mesh = upload(c, M.icosphere(5))["id"]
    job = submit(c, mesh, {"method": "taubin", "iterations": 10000}, operation="smooth")
    cur = wait_status(c, job["id"], ("running",), timeout=30)
    time.sleep(0.3)
    cur = c.get(f"/v1/jobs/{job['id']}").json
    expect(cur["status"] == "running" and 0 < cur["progress"] < 1, f"a long Taubin run: {cur}")
    bound = cancel_bound(cur)
    t0 = time.monotonic()
    r = c.delete(f"/v1/jobs/{job['id']}")
    expect(r.status == 202, f"DELETE running Taubin: {r.brief()}")
    done = poll_job(c, job["id"], timeout=60, interval=0.02)
    took = time.monotonic() - t0
    expect(done["status"] == "canceled", f"Taubin ended {done['status']}")
    expect(took <= bound, f"Taubin took {took:.2f}s to stop after DELETE (want <= {bound:.1f}s)")


@case(BASIC)
def test_upload_other_media_type_is_415(d):
    for ctype in ["image/png", "application/json", "video/mp4", "multipart/form-data"]:
        r = d.client.post("/v1/meshes", M.OCTAHEDRON, ctype)
        expect_problem(r, 415, "unsupported-media-type", where=ctype)


BAD_OBJS = [
    ("index out of range", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n", 4),
    ("zero index", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n", 4),
    ("nan coordinate", "v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n", 2),
    ("inf coordinate", "v 0 0 0\nv 1 0 0\nv 0 1 inf\nf 1 2 3\n", 3),
    ("bad number", "v 0 0 0\nv 1 0 0\nv 0 1 0x\nf 1 2 3\n", 3),
]


@case(BASIC)
def test_upload_bad_obj_is_400_invalid_mesh_with_line(d):
    for what, text, line in BAD_OBJS:
        r = d.client.post("/v1/meshes", text, "model/obj")
        expect_problem(r, 400, "invalid-mesh", line=line, where=what)
    r = d.client.post("/v1/meshes", bytes(range(256)) * 4, "model/obj")
    p = expect_problem(r, 400, "invalid-mesh", where="binary garbage as OBJ")
    expect(isinstance(p.get("line"), int) and p["line"] >= 1, f"garbage: no line in {p}")
    r = d.client.post("/v1/meshes", b"", "model/obj")
    expect_problem(r, 400, "invalid-mesh", where="empty body")
    r = d.client.post("/v1/meshes", b"\x00\x01\x02garbage", "application/octet-stream")
    expect(r.status in (400, 415), f"unsniffable octet-stream: {r.brief()}")


@case(BASIC)
def test_upload_draco(d):
    data = shared("spot.drc")
    r = d.client.post("/v1/meshes", data, "application/x-draco")
    if r.status == 415:
        raise Skip("application/x-draco is 415: Draco is not in this build yet")
    expect(r.status == 201, r.brief())
    expect(r.json["format"] == "drc" and r.json["faces"] == 5856, r.json)


@case(BASIC)
def test_upload_shared_bunny_facts_match_the_table(d):
    facts = upload(d.client, shared("stanford-bunny.obj"))
    got = {k: facts[k] for k in ["vertices", "faces", "components", "boundary_loops",
                                 "euler_characteristic", "unreferenced_vertices"]}
    want = {"vertices": 34834, "faces": 69451, "components": 1, "boundary_loops": 5,
            "euler_characteristic": -3, "unreferenced_vertices": 1113}
    expect(got == want, f"bunny facts {got} != {want}")
    CTX["bunny"] = facts["id"]


@case(BASIC)
def test_bunny_curvature_job_end_to_end(d):
    if "bunny" not in CTX:
        raise Skip("needs the bunny upload")
    c = d.client
    job = run_job(c, CTX["bunny"], {"method": "fit"}, timeout=120)
    expect(job["status"] == "succeeded", f"bunny curvature: {job['status']} {job['error']}")
    st = job["result"]["stats"]
    expect(st.get("vertices") == 34834, f"stats vertices {st.get('vertices')}")
    expect(st.get("gauss_bonnet_relative_error", 1) < 1e-9, f"Gauss-Bonnet {st}")
    r = c.get(f"/v1/meshes/{job['result']['mesh']}/data?format=json", timeout=60)
    j = r.json  # strict: NaN or Infinity in the body fails here
    expect(j["vertex_count"] == 34834 and len(j["fields"]["mean_curvature"]["data"]) == 34834,
           "bunny JSON result")


@case(BASIC)
def test_geodesic_sources_as_lists_and_factors_kept_per_mesh(d):
    c = d.client
    mesh = upload(c, M.icosphere(3))["id"]

    def geodesic(params):
        job = poll_job(c, submit(c, mesh, params, operation="geodesic")["id"], timeout=60)
        expect(job["status"] == "succeeded", f"geodesic {params}: {job['status']} {job['error']}")
        return job

    def factor_entries():
        return metric(metrics_samples(c.get("/metrics").text), "meshd_factor_cache_entries")

    j1 = geodesic({"sources": [0]})
    expect(j1["params"]["sources"] == [0] and j1["params"]["source_points"] == [], j1["params"])
    expect(j1["result"]["stats"]["factor_reused"] == 0, j1["result"]["stats"])
    # points as [[x, y, z], ...], flattened; the same mesh: the factors are reused
    j2 = geodesic({"source_points": [[1, 0, 0], [0, 1, 0]]})
    expect(j2["params"]["source_points"] == [1, 0, 0, 0, 1, 0], j2["params"])
    st = j2["result"]["stats"]
    expect(st["factor_reused"] == 1 and st["sources"] == 2, st)
    data = c.get(f"/v1/meshes/{j1['result']['mesh']}/data?format=json").json
    dist = data["fields"]["distance"]["data"]
    expect(dist[0] == 0 and min(dist) == 0 and abs(max(dist) - 3.14159) < 0.1,
           f"distances from vertex 0 of the unit sphere: {min(dist)} .. {max(dist)}")
    # deleting the mesh drops its factors
    before = factor_entries()
    expect(before >= 1, f"{before} factor cache entries")
    expect(c.delete(f"/v1/meshes/{mesh}").status == 204, "delete")
    expect(factor_entries() == before - 1, f"factor cache entries {before} -> {factor_entries()}")
    # lists as text in a query string
    r = c.post("/v1/process?operation=geodesic&format=json&sources=0,5", M.icosphere(2), "model/obj")
    expect(r.status == 200, r.brief()[:300])
    expect(r.json["stats"]["sources"] == 2 and len(r.json["fields"]["distance"]["data"]) == 162,
           r.json["stats"])


@case(BASIC)
def test_geodesic_source_errors_name_the_parameter(d):
    c = d.client
    mesh = upload(c, M.OCTAHEDRON)["id"]
    for params, name in [({}, "sources"), ({"sources": ["a"]}, "sources"),
                         ({"sources": {"a": 1}}, "sources"), ({"sources": [0.5]}, "sources"),
                         ({"source_points": [1, 2]}, "source_points"), ({"sources": [-1]}, "sources"),
                         ({"sources": list(range(4000))}, "sources")]:
        r = c.post_json("/v1/jobs", {"mesh": mesh, "operation": "geodesic", "params": params})
        expect_problem(r, 400, "invalid-parameter", param=name, where=f"params {str(params)[:60]}")
    r = c.post("/v1/process?operation=geodesic&sources=1,x", M.OCTAHEDRON, "model/obj")
    expect_problem(r, 400, "invalid-parameter", param="sources", where="sources=1,x")
    # a vertex the mesh does not have: known when the job runs
    job = poll_job(c, submit(c, mesh, {"sources": [6]}, operation="geodesic")["id"])
    expect(job["status"] == "failed", job["status"])
    expect_problem_object(job["error"], "unprocessable-mesh", 422, "job error")
    expect(job["error"].get("param") == "sources" and "out of range" in job["error"]["detail"], job["error"])


@case(BASIC)
def test_mesh_data_in_every_format_with_content_types_and_cache_headers(d):
    c = d.client
    mid = upload(c, M.OCTAHEDRON)["id"]
    for fmt, ctype in [(None, "model/obj"), ("obj", "model/obj"), ("ply", "application/x-ply"),
                       ("json", "application/json"), ("gltf", "model/gltf+json"),
                       ("glb", "model/gltf-binary")]:
        path = f"/v1/meshes/{mid}/data" + (f"?format={fmt}" if fmt else "")
        r = c.get(path)
        expect(r.status == 200 and r.media_type == ctype, f"want {ctype}: {r.brief()}")
        expect(r.header("Cache-Control") == "private, max-age=31536000, immutable",
               f"{path}: Cache-Control {r.header('Cache-Control')!r}")
        expect(r.header("ETag") == f'"{mid}-{fmt or "obj"}"', f"{path}: ETag {r.header('ETag')!r}")
        if fmt == "glb":
            expect(r.body[:4] == b"glTF" and int.from_bytes(r.body[8:12], "little") == len(r.body),
                   f"GLB header {r.body[:12]!r}, {len(r.body)} bytes")
        if fmt == "gltf":
            expect(json.loads(r.body)["accessors"][1]["count"] == 6, "glTF POSITION count")
        if ctype == "model/obj":
            expect(M.obj_counts(r.text) == (6, 8), f"OBJ counts {M.obj_counts(r.text)}")
        elif fmt == "ply":
            h = M.ply_header(r.body)
            expect(h and M.ply_element_count(h, "vertex") == 6 and
                   M.ply_element_count(h, "face") == 8, f"PLY header {h}")
        elif fmt == "json":
            j = r.json
            expect(j["vertex_count"] == 6 and j["face_count"] == 8 and len(j["vertices"]) == 18
                   and len(j["faces"]) == 24, f"JSON mesh {j}")


@case(BASIC)
def test_mesh_data_unknown_format_is_400_param_format(d):
    mid = upload(d.client, M.OCTAHEDRON)["id"]
    for fmt in ["xyz", "OBJ%20", "", "..%2Fobj", "drc%00"]:
        r = d.client.get(f"/v1/meshes/{mid}/data?format={fmt}")
        expect_problem(r, 400, "invalid-parameter", param="format", where=f"format={fmt!r}")


@case(BASIC)
def test_encoded_separators_in_the_path_are_404(d):
    # decided on the raw path: decoded, these would reach another resource (issue 18, 9)
    c = d.client
    mid = upload(c, M.OCTAHEDRON)["id"]
    for path in [f"/v1/meshes/{mid}%2fdata", f"/v1/meshes/{mid}%2Fdata", f"/v1/meshes/{mid}%00",
                 "/index.html%00.js", f"/v1/meshes%5C{mid}", "/%2e%2e%2fetc%2fpasswd"]:
        expect_problem(c.get(path), 404, "not-found", where=f"GET {path}")
    expect(c.get(f"/v1/meshes/{mid}/data").status == 200, "the plain path still works")


@case(BASIC)
def test_http11_without_host_is_400(d):
    s = raw_connect(d.port)
    s.sendall(b"GET /v1/health HTTP/1.1\r\n\r\n")
    r = read_response(s)
    s.close()
    expect(r is not None and r.status == 400, f"HTTP/1.1 without Host: {r and r.brief()}")
    s = raw_connect(d.port)
    s.sendall(b"GET /v1/health HTTP/1.0\r\n\r\n")  # HTTP/1.0 has no Host requirement
    r = read_response(s)
    s.close()
    expect(r is not None and r.status == 200, f"HTTP/1.0 without Host: {r and r.brief()}")


@case(BASIC)
def test_too_many_query_parameters_are_414_at_once(d):
    # issue 18, item 7: ~1,000 query parameters exhausted libmicrohttpd's pool: no answer
    # and a 20 s hang; now a 414 problem before anything else, and the daemon goes on
    for n in (101, 1000, 5000):
        query = "&".join(f"p{i}=1" for i in range(n))
        s = raw_connect(d.port)
        t0 = time.monotonic()
        s.sendall(f"GET /v1/health?{query} HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n".encode())
        r = read_response(s, timeout=5)
        s.close()
        took = time.monotonic() - t0
        expect(r is not None and r.status == 414, f"{n} query parameters: {r and r.brief()} after {took:.1f} s")
        expect_problem_object(json.loads(r.body), "uri-too-long", 414, f"{n} parameters")
        expect(f"{n} query parameters" in json.loads(r.body)["detail"], r.body)
    query = "&".join(f"p{i}=1" for i in range(100))
    expect(d.client.get(f"/v1/health?{query}").status == 200, "100 query parameters are fine")


def raw_status(port, request):
    s = raw_connect(port)
    s.sendall(request)
    r = read_response(s, timeout=5)
    s.close()
    return r


@case(BASIC)
def test_a_host_the_daemon_does_not_serve_is_421(d):
    # issue 18, item 14: DNS rebinding points a name the attacker owns at 127.0.0.1, and a
    # page of that name then reaches the daemon as same-origin, its name in Host
    for host in ["evil.example", "evil.example:8080", "127.0.0.1.evil.example", "localhost.evil.example"]:
        for req in [f"GET /v1/health HTTP/1.1\r\nHost: {host}\r\n\r\n",
                    f"POST /v1/meshes HTTP/1.1\r\nHost: {host}\r\nContent-Type: model/obj\r\n"
                    f"Content-Length: {len(M.OCTAHEDRON)}\r\n\r\n{M.OCTAHEDRON}"]:
            r = raw_status(d.port, req.encode())
            expect(r is not None and r.status == 421, f"Host {host}: {r and r.brief()}")
            expect_problem_object(json.loads(r.body), "misdirected-request", 421, f"Host {host}")
    for host in ["127.0.0.1", f"127.0.0.1:{d.port}", "localhost", f"LOCALHOST:{d.port}", "app.localhost",
                 "[::1]", f"[::1]:{d.port}", "10.1.2.3:80"]:
        r = raw_status(d.port, f"GET /v1/health HTTP/1.1\r\nHost: {host}\r\n\r\n".encode())
        expect(r is not None and r.status == 200, f"Host {host}: {r and r.brief()}")


@case(BASIC)
def test_malformed_http_is_refused_by_the_library(d):
    # issue 18, item 12: libmicrohttpd answers these itself (an HTML body it does not let
    # meshd replace, docs/http.md): the statuses are right and the daemon keeps serving
    cases = [
        ("a bad chunk size", b"POST /v1/meshes HTTP/1.1\r\nHost: 127.0.0.1\r\nTransfer-Encoding: chunked\r\n"
         b"Content-Type: model/obj\r\n\r\nZZZ\r\nabc\r\n0\r\n\r\n", 400),
        ("Content-Length -1", b"POST /v1/meshes HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Length: -1\r\n\r\n", 400),
        ("HTTP/0.9", b"GET /v1/health\r\n\r\n", 400),
        ("a header without a colon", b"GET /v1/health HTTP/1.1\r\nHost: 127.0.0.1\r\nBad\r\n\r\n", 400),
        ("the HTTP/2 preface", b"PRI * HTTP/2.0\r\n\r\nSM\r\n\r\n", 505),
        ("HTTP/3.0", b"GET /v1/health HTTP/3.0\r\nHost: 127.0.0.1\r\n\r\n", 505),
        ("a TLS hello", b"\x16\x03\x01\x02\x00\x01\x00\x01\xfc\x03\x03\r\n\r\n", None),
    ]
    for what, req, want in cases:
        r = raw_status(d.port, req)
        got = r.status if r else None
        expect(got == want, f"{what}: {r and r.brief()} (want {want})")
        expect(d.client.health().status == 200, f"health after {what}")


@case(BASIC)
def test_remesh_importance_map_is_a_picture_of_the_job(d):
    # issue 19: the importance map of a remesh was a CLI-only PNG (--importance-png)
    c = d.client
    body = M.icosphere(3)
    job = poll_job(c, submit(c, upload(c, body)["id"], {}, operation="remesh")["id"])
    expect(job["status"] == "succeeded", job["status"])
    pic = job["result"].get("picture")
    expect(pic == {"href": f"/v1/jobs/{job['id']}/picture", "name": "importance map", "type": "image/png"}, pic)
    r = c.get(pic["href"])
    expect(r.status == 200 and r.media_type == "image/png" and r.body[:8] == b"\x89PNG\r\n\x1a\n", r.brief())
    src = os.path.join(TMP, "pic-in.obj")
    with open(src, "w") as f:
        f.write(body)
    png = os.path.join(TMP, "pic.png")
    subprocess.run([MESHD, "process", "remesh", src, os.path.join(TMP, "pic-out.obj"), "--importance-png", png],
                   check=True, capture_output=True)
    with open(png, "rb") as f:
        expect(f.read() == r.body, "the HTTP picture is the CLI's --importance-png")
    other = run_job(c, upload(c, M.OCTAHEDRON)["id"], {"method": "cotan"})
    expect("picture" not in other["result"], other["result"].keys())
    expect_problem(c.get(f"/v1/jobs/{other['id']}/picture"), 404, "not-found", where="a curvature job's picture")


@case(BASIC)
def test_remesh_isotropic_over_http(d):
    # issue 16: the edge methods through a job and /v1/process: the feature field, the
    # method's stats, no importance map (so no picture)
    c = d.client
    mesh = upload(c, M.icosphere(3))["id"]
    job = poll_job(c, submit(c, mesh, {"method": "isotropic", "target_edge_length": 0.2}, operation="remesh")["id"])
    expect(job["status"] == "succeeded", f"{job['status']} {job.get('error')}")
    res = job["result"]
    expect("feature" in res["fields"] and "importance" not in res["fields"], res["fields"])
    st = res["stats"]
    expect(st["method"] == "isotropic" and st["target_edge_length"] == 0.2 and st["min_angle_deg"] >= 30, st)
    expect("picture" not in res, res.keys())
    expect_problem(c.get(f"/v1/jobs/{job['id']}/picture"), 404, "not-found", where="an isotropic remesh's picture")
    r = c.post("/v1/process?operation=remesh&method=adaptive&tolerance=0.001&format=json", M.icosphere(3), "model/obj")
    expect(r.status == 200 and r.json["stats"]["method"] == "adaptive", r.brief()[:300])
    r = c.post("/v1/process?operation=remesh&method=isotropic&target_edge_length=0.00001", M.icosphere(3), "model/obj")
    expect_problem(r, 422, "unprocessable-mesh", param="target_edge_length", where="an edge length making 1e10 vertices")


@case(BASIC)
def test_a_pipeline_of_steps_runs_as_one_job(d):
    # issue 19: smooth -> remesh -> curvature -> geodesic in one job; progress and stats per
    # step; fields of steps that left the mesh as it was are carried
    c = d.client
    mesh = upload(c, M.icosphere(3))["id"]
    steps = [{"operation": "smooth", "params": {"iterations": 2}},
             {"operation": "remesh", "params": {"target_vertices": 300}},
             {"operation": "curvature", "params": {"method": "cotan"}},
             {"operation": "geodesic", "params": {"sources": [0]}}]
    r = c.post_json("/v1/jobs", {"mesh": mesh, "steps": steps})
    expect(r.status == 202, r.brief())
    job = r.json
    expect(job["operation"] == "smooth,remesh,curvature,geodesic" and job["params"] == {}, job)
    expect([s["operation"] for s in job["steps"]] == ["smooth", "remesh", "curvature", "geodesic"], job["steps"])
    expect(job["steps"][0]["params"]["iterations"] == 2 and job["steps"][2]["params"]["method"] == "cotan",
           "the steps' resolved parameters")
    job = poll_job(c, job["id"])
    expect(job["status"] == "succeeded", job)
    res = job["result"]
    expect([s["operation"] for s in res["steps"]] == ["smooth", "remesh", "curvature", "geodesic"], res["steps"])
    expect(res["stats"]["operation"] == "geodesic" and res["steps"][1]["stats"]["operation"] == "remesh", res["stats"])
    for f in ("mean_curvature", "normal", "distance"):
        expect(f in res["fields"], f"field {f} in {res['fields']}")
    expect("displacement" not in res["fields"], "smooth's field is not carried: remesh changed the mesh")
    expect(res.get("picture", {}).get("name") == "importance map", res.get("picture"))
    data = c.get(f"/v1/meshes/{res['mesh']}/data?format=json").json
    expect(abs(data["vertex_count"] - 300) < 40 and data["fields"]["distance"]["data"][0] == 0, data["vertex_count"])


@case(BASIC)
def test_a_pipeline_is_checked_whole_and_a_failure_names_its_step(d):
    c = d.client
    mesh = upload(c, M.icosphere(2))["id"]
    r = c.post_json("/v1/jobs", {"mesh": mesh, "steps": [{"operation": "smooth"},
                                                         {"operation": "remesh", "params": {"target_vertices": 5}}]})
    expect_problem(r, 400, "invalid-parameter", param="target_vertices", where="step 2's parameter")
    expect(r.json["detail"].startswith("step 2 of 2 (remesh): "), r.json["detail"])
    r = c.post_json("/v1/jobs", {"mesh": mesh, "steps": [{"operation": "smooth"}, {"operation": "melt"}]})
    expect_problem(r, 400, "unknown-operation", where="an unknown step")
    expect("step 2 of 2" in r.json["detail"], r.json["detail"])
    for body in [{"mesh": mesh, "operation": "smooth", "steps": [{"operation": "smooth"}]},
                 {"mesh": mesh, "steps": []}, {"mesh": mesh, "steps": [{"operation": "smooth"}] * 9},
                 {"mesh": mesh, "steps": [{"operation": "smooth", "extra": 1}]}]:
        expect_problem(c.post_json("/v1/jobs", body), 400, "bad-request", where=f"steps {str(body)[:60]}")
    # refused while it runs: the second step's source is out of range
    r = c.post_json("/v1/jobs", {"mesh": mesh, "steps": [{"operation": "curvature"},
                                                         {"operation": "geodesic", "params": {"sources": [99999]}}]})
    expect(r.status == 202, r.brief())
    job = poll_job(c, r.json["id"])
    expect(job["status"] == "failed", job["status"])
    expect_problem_object(job["error"], "unprocessable-mesh", 422, "a step that fails")
    expect(job["error"]["detail"].startswith("step 2 of 2 (geodesic): "), job["error"]["detail"])


@case(BASIC)
def test_job_json_is_strict(d):
    c = d.client
    mesh = upload(c, M.OCTAHEDRON)["id"]
    good = '{"mesh": "%s", "operation": "curvature"}' % mesh
    for body, words in [(good + " x", "after the JSON value"), (good + "{}", "after the JSON value"),
                        ('{"mesh": "%s", "mesh": "%s", "operation": "curvature"}' % (mesh, mesh), "appears twice"),
                        ('{"mesh": "%s", "operation": "curvature", "params": {"method": "fit", "method": "cotan"}}' % mesh,
                         "appears twice"),
                        ('{"mesh": "%s\\u0000junk", "operation": "curvature"}' % mesh, "NUL"),
                        (good[:-1] + ', "x\u0000": 1}', "NUL")]:
        r = c.post("/v1/jobs", body.encode("latin-1"), "application/json")
        expect_problem(r, 400, "invalid-json", where=f"body {body[-40:]!r}")
        expect(words in (r.json or {}).get("detail", ""), f"{body[-30:]!r}: {r.json}")
    r = c.post("/v1/jobs", good.encode(), "application/jsonx")
    expect_problem(r, 415, "unsupported-media-type", where="application/jsonx")
    for ct in ["application/json", "application/json; charset=utf-8", "Application/JSON"]:
        r = c.post("/v1/jobs", (good + " \n").encode(), ct)
        expect(r.status == 202, f"{ct} with trailing whitespace: {r.brief()}")


@case(BASIC)
def test_state_changes_from_another_origin_are_403(d):
    # a page elsewhere can make a browser POST text/plain or a form without a preflight
    # (issue 18, 14): refused unless it comes from the daemon's own origin
    c = d.client
    evil = {"Origin": "https://evil.example"}
    r = c.post("/v1/meshes", M.OCTAHEDRON, "text/plain", headers=evil)
    expect_problem(r, 403, "forbidden-origin", where="upload from another origin")
    mid = upload(c, M.OCTAHEDRON)["id"]
    r = c.post("/v1/jobs", json.dumps({"mesh": mid, "operation": "curvature"}).encode(), "text/plain",
               headers=evil)
    expect_problem(r, 403, "forbidden-origin", where="a job from another origin")
    r = c.post("/v1/process?operation=curvature", M.OCTAHEDRON, "text/plain", headers={"Origin": "null"})
    expect_problem(r, 403, "forbidden-origin", where="process from an opaque origin")
    expect_problem(c.delete(f"/v1/meshes/{mid}", headers=evil), 403, "forbidden-origin",
                   where="DELETE from another origin")
    expect(c.get(f"/v1/meshes/{mid}", headers=evil).status == 200, "a GET changes nothing: answered")
    own = {"Origin": f"http://{c.host}:{c.port}"}  # the viewer's own page
    expect(c.post("/v1/meshes", M.OCTAHEDRON, "model/obj", headers=own).status == 201, "upload from the daemon's origin")
    expect(c.delete(f"/v1/meshes/{mid}", headers=own).status == 204, "DELETE from the daemon's origin")


@case(BASIC)
def test_delete_mesh_is_204_then_404(d):
    c = d.client
    before = health(c)
    mid = upload(c, M.OCTAHEDRON)["id"]
    r = c.delete(f"/v1/meshes/{mid}")
    expect(r.status == 204 and r.body == b"", f"DELETE: {r.brief()}")
    for path in [f"/v1/meshes/{mid}", f"/v1/meshes/{mid}/data"]:
        expect_problem(c.get(path), 404, "not-found", where=f"GET {path} after DELETE")
    expect_problem(c.delete(f"/v1/meshes/{mid}"), 404, "not-found", where="second DELETE")
    after = health(c)
    expect(after["meshes_stored"] == before["meshes_stored"] and
           after["bytes_stored"] == before["bytes_stored"], f"store {before} -> {after}")


@case(BASIC)
def test_health_counts_stored_meshes_and_bytes(d):
    c = d.client
    before = health(c)
    f = upload(c, M.icosphere(2))
    mid = health(c)
    expect(mid["meshes_stored"] == before["meshes_stored"] + 1, f"{before} -> {mid}")
    expect(mid["bytes_stored"] > before["bytes_stored"], f"{before} -> {mid}")
    c.delete(f"/v1/meshes/{f['id']}")
    after = health(c)
    expect(after["meshes_stored"] == before["meshes_stored"], f"{before} -> {after}")


@case(BASIC)
def test_unknown_ids_are_404(d):
    c = d.client
    real = upload(c, M.OCTAHEDRON)["id"]
    rid = random_id()
    for method, path in [("GET", f"/v1/meshes/{rid}"), ("GET", f"/v1/meshes/{rid}/data"),
                         ("DELETE", f"/v1/meshes/{rid}"), ("GET", f"/v1/jobs/{rid}"),
                         ("DELETE", f"/v1/jobs/{rid}"), ("GET", f"/v1/meshes/{real.upper()}"),
                         ("GET", f"/v1/meshes/{real[:31]}"), ("GET", f"/v1/meshes/{real}0"),
                         ("GET", "/v1/meshes/xyz"), ("GET", f"/v1/jobs/{real}"),
                         ("GET", f"/v1/meshes/{'g' * 32}"), ("DELETE", "/v1/jobs/1")]:
        expect_problem(c.request(method, path), 404, "not-found", where=f"{method} {path}")


PATH_TRICKS = ["/v1/meshes/../../etc/passwd", "/v1/meshes/..%2F..%2Fetc%2Fpasswd",
               "/v1/meshes/%2e%2e%2f%2e%2e%2fetc%2fpasswd", "/v1/meshes/%2e%2e/%2e%2e/etc/passwd",
               "/v1/meshes/..%2f..%2f..%2f..%2fetc%2fpasswd/data",
               "/v1/meshes/%2e%2e%2f%2e%2e%2fetc%2fpasswd/data?format=obj",
               "/v1/jobs/..%2F..%2F..%2Fetc%2Fpasswd", "/v1/meshes/%00", "/v1/meshes/a%00b/data",
               "/v1/meshes/" + "a" * 4000, "/v1/meshes/%252e%252e%252f", "/v1/meshes/~root",
               "/v1/meshes/.", "/v1/meshes/..", "/v1/../../../../etc/passwd"]


@case(BASIC)
def test_path_tricks_are_404_and_never_reach_a_file(d):
    for path in PATH_TRICKS:
        # DELETE on a .../data path: 404 (bad id) or 405 (no DELETE there) are both fair
        for method in ["GET"] if "/data" in path else ["GET", "DELETE"]:
            r = d.client.request(method, path)
            expect(b"root:" not in r.body, f"{method} {path} leaked a file: {r.brief()}")
            expect_problem(r, 404, "not-found", where=f"{method} {path}")


@case(BASIC)
def test_unknown_routes_are_404(d):
    # ("/" is the web viewer's index, tests/api/test_static.py; these are no file there)
    for path in ["/v1", "/v1/nope", "/v2/health", "/v1/healthz", "/v1/health/x",
                 "/v1/meshes/{id}", "/metrics/x", "/v1/operations/curvature/x"]:
        expect_problem(d.client.get(path), 404, "not-found", where=path)


@case(BASIC)
def test_wrong_method_is_405_with_allow(d):
    c = d.client
    mid = upload(c, M.OCTAHEDRON)["id"]
    job = run_job(c, mid, {"method": "cotan"})
    jid = job["id"]
    table = [("PUT", "/v1/health", {"GET"}), ("POST", "/v1/ready", {"GET"}),
             ("DELETE", "/metrics", {"GET"}), ("POST", "/v1/operations", {"GET"}),
             ("PUT", "/v1/meshes", {"POST"}), ("PUT", f"/v1/meshes/{mid}", {"GET", "DELETE"}),
             ("POST", f"/v1/meshes/{mid}/data", {"GET"}), ("PUT", "/v1/jobs", {"POST"}),
             ("PATCH", f"/v1/jobs/{jid}", {"GET", "DELETE"}), ("GET", "/v1/process", {"POST"})]
    for method, path, allowed in table:
        r = c.request(method, path, body=b"" if method in ("PUT", "POST", "PATCH") else None)
        expect_problem(r, 405, "method-not-allowed", where=f"{method} {path}")
        allow = {m.strip().upper() for m in (r.header("Allow") or "").split(",") if m.strip()}
        expect(allow - {"HEAD", "OPTIONS"} == allowed, f"{method} {path}: Allow "
               f"{r.header('Allow')!r}, want {sorted(allowed)}")


@case(BASIC)
def test_head_is_answered_like_get(d):
    c = d.client
    mesh = upload(c, M.OCTAHEDRON)["id"]
    for path in ["/v1/health", "/v1/operations", f"/v1/meshes/{mesh}",
                 f"/v1/meshes/{mesh}/data?format=ply"]:
        g, h = c.get(path), c.request("HEAD", path)
        expect(h.status == g.status == 200 and h.body == b"", f"HEAD {path}: {h.brief()}")
        expect(h.media_type == g.media_type, f"HEAD {path}: {h.media_type} vs GET "
               f"{g.media_type}")
    r = c.request("PUT", "/v1/health", body=b"")
    allow = {m.strip().upper() for m in (r.header("Allow") or "").split(",")}
    expect("HEAD" in allow and "GET" in allow, f"Allow of /v1/health: {r.header('Allow')!r}")


@case(BASIC)
def test_body_on_get_or_delete_is_400(d):
    c = d.client
    mesh = upload(c, M.OCTAHEDRON)["id"]
    for method, path in [("GET", "/v1/health"), ("GET", f"/v1/meshes/{mesh}"),
                         ("DELETE", f"/v1/meshes/{mesh}")]:
        r = c.request(method, path, body=b"{}", headers={"Content-Type": "application/json"})
        expect_problem(r, 400, "bad-request", where=f"{method} {path} with a body")
    expect(c.get(f"/v1/meshes/{mesh}").status == 200, "the mesh survived a DELETE with a body")


@case(BASIC)
def test_options_without_cors_is_204_with_allow(d):
    r = d.client.request("OPTIONS", "/v1/meshes")
    expect(r.status == 204 and r.body == b"", f"OPTIONS /v1/meshes: {r.brief()}")
    allow = {m.strip().upper() for m in (r.header("Allow") or "").split(",")}
    expect("POST" in allow, f"OPTIONS /v1/meshes Allow {r.header('Allow')!r}")
    expect(r.header("Access-Control-Allow-Origin") is None, "CORS headers without --cors-origin")


@case(BASIC)
def test_mesh_data_if_none_match_is_304(d):
    c = d.client
    mesh = upload(c, M.OCTAHEDRON)["id"]
    r = c.get(f"/v1/meshes/{mesh}/data?format=json")
    etag = r.header("ETag")
    expect(r.status == 200 and etag, r.brief())
    r = c.get(f"/v1/meshes/{mesh}/data?format=json", headers={"If-None-Match": etag})
    expect(r.status == 304 and r.body == b"", f"If-None-Match {etag}: {r.brief()}")
    r = c.get(f"/v1/meshes/{mesh}/data?format=obj", headers={"If-None-Match": etag})
    expect(r.status == 200, f"another format's ETag must not match: {r.brief()}")


@case(BASIC)
def test_no_cors_headers_without_cors_origin(d):
    r = d.client.get("/v1/health", headers={"Origin": "https://evil.example"})
    expect(r.header("Access-Control-Allow-Origin") is None,
           f"ACAO {r.header('Access-Control-Allow-Origin')!r} without --cors-origin")


@case(BASIC)
def test_job_lifecycle_queued_to_succeeded_with_result(d):
    c = d.client
    mesh = upload(c, M.icosphere(2))["id"]
    op = op_spec("curvature")
    job = submit(c, mesh, {"method": "cotan"})
    missing = [k for k in JOB_KEYS if k not in job]
    expect(not missing, f"job lacks {missing}: {job}")
    expect(job["status"] in ("queued", "running", "succeeded"), job)
    expect(job["operation"] == "curvature" and job["mesh"] == mesh, job)
    want_params = {p["name"]: p["default"] for p in op["params"]}
    want_params["method"] = "cotan"
    expect(job["params"] == want_params, f"resolved params {job['params']} != {want_params}")
    expect(0 <= job["progress"] <= 1, job)
    ts(job["created_at"])
    if job["status"] == "queued":
        expect(job["started_at"] is None and job["finished_at"] is None, job)
    expect(job["error"] is None, job)
    done = poll_job(c, job["id"])
    expect(done["status"] == "succeeded", f"job ended {done['status']}: {done.get('error')}")
    expect(done["progress"] == 1, f"succeeded with progress {done['progress']}")
    t0, t1, t2 = ts(done["created_at"]), ts(done["started_at"]), ts(done["finished_at"])
    expect(t0 <= t1 <= t2, f"timestamps out of order: {done}")
    expect(done["error"] is None, done)
    res = done["result"]
    expect(isinstance(res, dict) and HEX32.match(str(res.get("mesh"))) and res["mesh"] != mesh,
           f"result {res}")
    names = [f["name"] for f in op["fields"]]
    expect(sorted(res["fields"]) == sorted(names), f"result fields {res['fields']} != {names}")
    expect(isinstance(res["stats"], dict) and "time_total_s" in res["stats"], res["stats"])
    r = c.get(f"/v1/meshes/{res['mesh']}")
    expect(r.status == 200, r.brief())
    facts = r.json
    expect(facts["source_job"] == job["id"] and sorted(facts["fields"]) == sorted(names) and
           facts["vertices"] == 162, f"result mesh facts {facts}")
    CTX["lifecycle"] = (mesh, done)


@case(BASIC)
def test_result_data_in_every_format_carries_the_fields(d):
    if "lifecycle" not in CTX:
        raise Skip("needs the lifecycle test's result")
    c = d.client
    res = CTX["lifecycle"][1]["result"]
    op = op_spec("curvature")
    dims = {f["name"]: f["dims"] for f in op["fields"]}
    r = c.get(f"/v1/meshes/{res['mesh']}/data?format=json")
    expect(r.status == 200 and r.media_type == "application/json", r.brief())
    j = r.json
    expect(j["vertex_count"] == 162 and j["face_count"] == 320, {k: j.get(k) for k in
           ("vertex_count", "face_count")})
    expect(len(j["vertices"]) == 3 * 162 and len(j["faces"]) == 3 * 320, "array lengths")
    expect(set(j["fields"]) == set(dims), f"JSON fields {sorted(j['fields'])}")
    for name, f in j["fields"].items():
        expect(f["dims"] == dims[name] and len(f["data"]) == dims[name] * 162,
               f"field {name}: dims {f['dims']}, {len(f['data'])} numbers")
        expect(all(isinstance(x, (int, float)) for x in f["data"]), f"{name} has non-numbers")
    r = c.get(f"/v1/meshes/{res['mesh']}/data?format=ply")
    h = M.ply_header(r.body)
    expect(r.status == 200 and h and M.ply_element_count(h, "vertex") == 162, r.brief()[:200])
    props = [ln for ln in h if ln.startswith("property ") and " list " not in ln]
    expect(len(props) == 3 + sum(dims.values()), f"PLY has {len(props)} vertex properties, "
           f"want 3 + {sum(dims.values())}")
    r = c.get(f"/v1/meshes/{res['mesh']}/data?format=obj")
    expect(r.status == 200 and M.obj_counts(r.text) == (162, 320), r.brief()[:200])


@case(BASIC)
def test_result_mesh_is_the_input_of_a_second_job(d):
    if "lifecycle" not in CTX:
        raise Skip("needs the lifecycle test's result")
    c = d.client
    first = CTX["lifecycle"][1]
    second = run_job(c, first["result"]["mesh"], {"method": "fit", "fit_rings": 1})
    expect(second["status"] == "succeeded", second)
    expect(second["mesh"] == first["result"]["mesh"], second)
    expect(second["result"]["mesh"] not in (first["result"]["mesh"], first["mesh"]), second)


@case(BASIC)
def test_same_job_twice_gives_byte_identical_results(d):
    c = d.client
    mesh = upload(c, M.icosphere(3))["id"]
    a = submit(c, mesh, {"method": "fit"})
    b = submit(c, mesh, {"method": "fit"})
    a, b = poll_job(c, a["id"]), poll_job(c, b["id"])
    for fmt in ["ply", "obj"]:
        ra = c.get(f"/v1/meshes/{a['result']['mesh']}/data?format={fmt}")
        rb = c.get(f"/v1/meshes/{b['result']['mesh']}/data?format={fmt}")
        expect(ra.status == rb.status == 200 and ra.body == rb.body,
               f"{fmt}: two runs of the same job differ")


BAD_PARAMS = [({"method": 5}, "method"), ({"method": "foo"}, "method"),
              ({"method": None}, "method"), ({"fit_rings": 9}, "fit_rings"),
              ({"fit_rings": 0}, "fit_rings"), ({"fit_rings": 1.5}, "fit_rings"),
              ({"fit_rings": "2"}, "fit_rings"), ({"fit_rings": True}, "fit_rings"),
              ({"fit_rings": [2]}, "fit_rings"), ({"fit_rings": 1e300}, "fit_rings"),
              ({"colour": "red"}, "colour")]


@case(BASIC)
def test_job_parameter_errors_are_400_naming_the_param(d):
    c = d.client
    mesh = upload(c, M.OCTAHEDRON)["id"]
    for params, name in BAD_PARAMS:
        r = c.post_json("/v1/jobs", {"mesh": mesh, "operation": "curvature", "params": params})
        expect_problem(r, 400, "invalid-parameter", param=name, where=f"params {params}")


@case(BASIC)
def test_job_request_errors(d):
    c = d.client
    mesh = upload(c, M.OCTAHEDRON)["id"]
    cases = [
        ({"mesh": mesh, "operation": "frobnicate"}, 400, {"unknown-operation"}),
        ({"mesh": random_id(), "operation": "curvature"}, 404, {"not-found"}),
        ({"mesh": "../../etc/passwd", "operation": "curvature"}, 404, {"not-found"}),
        ({"mesh": mesh, "operation": "curvature", "priority": 1}, 400, {"bad-request"}),
        ({"mesh": mesh}, 400, {"bad-request", "unknown-operation"}),
        ({"operation": "curvature"}, 400, {"bad-request"}),
        ({"mesh": 12, "operation": "curvature"}, 400, {"bad-request"}),
        ({"mesh": mesh, "operation": 7}, 400, {"bad-request", "unknown-operation"}),
        ({"mesh": mesh, "operation": "curvature", "params": "x"}, 400,
         {"bad-request", "invalid-parameter"}),
        ({"mesh": mesh, "operation": "curvature", "params": [1]}, 400,
         {"bad-request", "invalid-parameter"}),
        ([], 400, {"bad-request"}), ("just a string", 400, {"bad-request"}),
        (42, 400, {"bad-request"}), (None, 400, {"bad-request"}),
    ]
    for body, status, slugs in cases:
        r = c.post_json("/v1/jobs", json.dumps(body))
        expect(r.status == status, f"body {body!r}: want {status} {slugs}; got {r.brief()}")
        slug = str(r.json.get("type", "")).rsplit(":", 1)[-1]
        expect(slug in slugs, f"body {body!r}: type {r.json.get('type')!r}, want one of {slugs}")
        expect_problem(r, status, slug, where=f"body {body!r}")


MALFORMED_JSON = [b'{"mesh": ', b"{mesh: 1}", b"{'mesh': 'x'}", b'{"mesh": "a",}', b"",
                  b"\xff\xfe\x00{", b'{"mesh": "a"} trailing', b"[" * 100000,
                  b'{"a":' * 50000, b'"\\ud800"', b"NaN", b'{"mesh": "\x00"}']


@case(BASIC)
def test_malformed_json_is_400_and_does_not_crash(d):
    for body in MALFORMED_JSON:
        r = d.client.post("/v1/jobs", body, "application/json")
        expect(r.status == 400, f"body {body[:40]!r}: {r.brief()}")
        slug = str(r.json.get("type", "")).rsplit(":", 1)[-1]
        expect(slug in ("invalid-json", "bad-request"), f"body {body[:40]!r}: {r.brief()}")
        expect_problem(r, 400, slug, where=f"body {body[:40]!r}")
        expect(d.client.health().status == 200, f"health after {body[:40]!r}")


@case(BASIC)
def test_process_round_trip_answers_the_result_in_the_upload_format(d):
    c = d.client
    r = c.post("/v1/process?operation=curvature&method=cotan", M.OCTAHEDRON, "model/obj")
    expect(r.status == 200 and r.media_type == "model/obj", r.brief()[:300])
    expect(M.obj_counts(r.text) == (6, 8), f"OBJ counts {M.obj_counts(r.text)}")
    jid = r.header("X-Meshd-Job")
    expect(jid and HEX32.match(jid), f"X-Meshd-Job {jid!r}")
    expect(r.header("Location") == f"/v1/jobs/{jid}", f"Location {r.header('Location')!r}")
    job = c.get(f"/v1/jobs/{jid}").json
    expect(job["status"] == "succeeded" and job["params"]["method"] == "cotan", job)


@case(BASIC)
def test_process_format_json_has_fields_and_stats(d):
    c = d.client
    r = c.post("/v1/process?operation=curvature&format=json&fit_rings=3", M.icosphere(1),
               "model/obj")
    expect(r.status == 200 and r.media_type == "application/json", r.brief()[:300])
    j = r.json
    dims = {f["name"]: f["dims"] for f in op_spec("curvature")["fields"]}
    expect(j["vertex_count"] == 42 and set(j.get("fields", {})) == set(dims), sorted(j))
    for name, f in j["fields"].items():
        expect(len(f["data"]) == dims[name] * 42, f"{name}: {len(f['data'])} numbers")
    expect(isinstance(j.get("stats"), dict) and "time_total_s" in j["stats"], j.get("stats"))
    job = c.get(f"/v1/jobs/{r.header('X-Meshd-Job')}").json
    expect(job["params"]["fit_rings"] == 3, f"fit_rings=3 as text: {job['params']}")
    r = c.post("/v1/process?operation=curvature&format=ply", M.OCTAHEDRON, "model/obj")
    expect(r.status == 200 and r.media_type == "application/x-ply", r.brief()[:200])


@case(BASIC)
def test_process_runs_a_pipeline(d):
    # operation=OP1,OP2 with STEP.NAME parameters, as the CLI: one job of steps, the fields
    # of both (curvature leaves the smoothed mesh as it is), each step's stats
    c = d.client
    r = c.post("/v1/process?operation=smooth,curvature&format=json&smooth.iterations=2&2.method=cotan",
               M.icosphere(2), "model/obj")
    expect(r.status == 200 and r.media_type == "application/json", r.brief()[:300])
    expect({"displacement", "mean_curvature"} <= set(r.json["fields"]), sorted(r.json["fields"]))
    expect(r.json["stats"]["method"] == "cotan", r.json["stats"])
    job = c.get(f"/v1/jobs/{r.header('X-Meshd-Job')}").json
    expect(job["operation"] == "smooth,curvature", job["operation"])
    expect([s["params"].get("iterations") for s in job["steps"]][:1] == [2], job["steps"])
    expect([s["operation"] for s in job["result"]["steps"]] == ["smooth", "curvature"], job["result"])
    # a plain NAME goes to every step that has it; a step's refusal names the step
    r = c.post("/v1/process?operation=smooth,smooth&iterations=3&format=json", M.OCTAHEDRON, "model/obj")
    job = c.get(f"/v1/jobs/{r.header('X-Meshd-Job')}").json
    expect(r.status == 200 and [s["params"]["iterations"] for s in job["steps"]] == [3, 3], job.get("steps"))
    for query, slug, param, detail in [
            ("operation=smooth,remesh&remesh.target_vertices=5", "invalid-parameter", "target_vertices",
             "step 2 of 2 (remesh)"),
            ("operation=smooth,curvature&3.method=fit", "invalid-parameter", "3.method", "no such step"),
            ("operation=smooth,curvature&colour=red", "invalid-parameter", "colour", "no step of the pipeline"),
            ("operation=smooth,curvature&iterations=2&smooth.iterations=3", "invalid-parameter", "iterations",
             "given twice"),
            ("operation=smooth,melt", "unknown-operation", "operation", "no operation 'melt'"),
            ("operation=smooth,,curvature", "unknown-operation", "operation", "no operation ''"),
            ("operation=" + ",".join(["smooth"] * 9), "invalid-parameter", "operation", "more than 8 steps")]:
        r = c.post(f"/v1/process?{query}", M.OCTAHEDRON, "model/obj")
        p = expect_problem(r, 400, slug, param=param, where=query)
        expect(detail in (p or {}).get("detail", r.text), f"{query}: {r.text[:300]}")


@case(BASIC)
def test_process_errors(d):
    c = d.client
    oct_ = M.OCTAHEDRON
    for query, status, slug, param in [
            ("operation=frobnicate", 400, "unknown-operation", None),
            ("operation=curvature&fit_rings=abc", 400, "invalid-parameter", "fit_rings"),
            ("operation=curvature&fit_rings=9", 400, "invalid-parameter", "fit_rings"),
            ("operation=curvature&fit_rings=1.5", 400, "invalid-parameter", "fit_rings"),
            ("operation=curvature&method=foo", 400, "invalid-parameter", "method"),
            ("operation=curvature&colour=red", 400, "invalid-parameter", "colour"),
            ("operation=curvature&format=xyz", 400, "invalid-parameter", "format")]:
        r = c.post(f"/v1/process?{query}", oct_, "model/obj")
        expect_problem(r, status, slug, param=param, where=query)
    r = c.post("/v1/process", oct_, "model/obj")
    expect_problem(r, 400, "invalid-parameter", param="operation", where="no operation")
    for query in ["operation=curvature&method=cotan&method=fit",
                  "operation=curvature&operation=curvature"]:
        r = c.post(f"/v1/process?{query}", oct_, "model/obj")
        expect(r.status == 400 and r.media_type == "application/problem+json",
               f"a parameter given twice ({query}): {r.brief()}")
    r = c.post("/v1/process?operation=curvature", BAD_OBJS[0][1], "model/obj")
    expect_problem(r, 400, "invalid-mesh", line=4, where="process with a bad OBJ")
    r = c.post("/v1/process?operation=curvature", oct_, "image/png")
    expect_problem(r, 415, "unsupported-media-type", where="process image/png")


@case(BASIC)
def test_unprocessable_mesh_is_422(d):
    ops = {op["name"]: op for op in ops_table()["operations"]}
    op = ops.get("parameterize")
    if op is None:
        raise Skip("no operation can return 422 yet (parameterize is not in the operation "
                   "table): a closed mesh for fixed-boundary parameterization will be the case")
    params = {}
    for p in op["params"]:
        if p["name"] == "method":
            fixed = [m for m in p.get("enum", []) if m in ("tutte", "harmonic", "mean_value",
                                                          "shape_preserving")]
            if not fixed:
                raise Skip(f"parameterize has no fixed-boundary method: {p}")
            params["method"] = fixed[0]
        elif p["name"] == "cut":
            expect("none" in p.get("enum", []), f"parameterize cut has no 'none': {p}")
            params["cut"] = "none"
    c = d.client
    mesh = upload(c, M.OCTAHEDRON)["id"]
    job = poll_job(c, submit(c, mesh, params, operation="parameterize")["id"])
    expect(job["status"] == "failed", f"closed mesh, {params}: {job['status']}")
    expect_problem_object(job["error"], "unprocessable-mesh", 422, "job error")
    q = "&".join(f"{k}={str(v).lower() if isinstance(v, bool) else v}" for k, v in params.items())
    r = c.post(f"/v1/process?operation=parameterize&{q}", M.OCTAHEDRON, "model/obj")
    expect_problem(r, 422, "unprocessable-mesh", where="process")


@case(BASIC)
def test_metrics_names_types_and_counts_go_up(d):
    c = d.client
    r = c.get("/metrics")
    expect(r.status == 200 and r.media_type == "text/plain" and
           "version=0.0.4" in (r.header("Content-Type") or ""), r.brief()[:200])
    text = r.text
    for name, kind in [("meshd_http_requests_total", "counter"), ("meshd_jobs_total", "counter"),
                       ("meshd_job_duration_seconds", "histogram"),
                       ("meshd_queue_depth", "gauge"), ("meshd_queue_capacity", "gauge"),
                       ("meshd_jobs_running", "gauge"), ("meshd_meshes_stored", "gauge"),
                       ("meshd_stored_bytes", "gauge")]:
        expect(re.search(rf"^# TYPE {name} {kind}$", text, re.M),
               f"/metrics lacks '# TYPE {name} {kind}'")
    s0 = metrics_samples(text)
    h0 = metric(s0, "meshd_http_requests_total", route="/v1/health", method="GET", status="200")
    j0 = metric(s0, "meshd_jobs_total", operation="curvature", outcome="succeeded")
    n0 = metric(s0, "meshd_job_duration_seconds_count", operation="curvature")
    for _ in range(3):
        c.health()
    mesh = upload(c, M.OCTAHEDRON)["id"]
    c.get(f"/v1/meshes/{mesh}")
    expect(run_job(c, mesh)["status"] == "succeeded", "job")
    text = c.get("/metrics").text
    s1 = metrics_samples(text)
    h1 = metric(s1, "meshd_http_requests_total", route="/v1/health", method="GET", status="200")
    j1 = metric(s1, "meshd_jobs_total", operation="curvature", outcome="succeeded")
    n1 = metric(s1, "meshd_job_duration_seconds_count", operation="curvature")
    expect(h1 >= h0 + 3, f"requests_total for GET /v1/health 200: {h0} -> {h1}")
    expect(j1 == j0 + 1, f"jobs_total curvature succeeded: {j0} -> {j1}")
    expect(n1 == n0 + 1, f"job_duration_seconds_count curvature: {n0} -> {n1}")
    inf = metric(s1, "meshd_job_duration_seconds_bucket", operation="curvature", le="+Inf")
    expect(inf == n1, f"+Inf bucket {inf} != count {n1}")
    expect(metric(s1, "meshd_http_requests_total", route="/v1/meshes/{id}", method="GET") >= 1,
           "no requests_total sample with route=\"/v1/meshes/{id}\"")
    raw = [ls for (n, ls) in s1 if n == "meshd_http_requests_total"
           for k, v in ls if k == "route" and re.search(r"[0-9a-f]{32}", v)]
    expect(not raw, f"route label holds a raw path: {raw[:2]}")
    stored = metric(s1, "meshd_meshes_stored")
    expect(stored == health(c)["meshes_stored"], f"meshd_meshes_stored {stored} vs health")


@case(BASIC)
def test_json_responses_are_no_store(d):
    c = d.client
    mesh = upload(c, M.OCTAHEDRON)["id"]
    job = run_job(c, mesh)
    for path in ["/v1/health", "/v1/ready", "/v1/operations", f"/v1/meshes/{mesh}",
                 f"/v1/jobs/{job['id']}", "/metrics"]:
        r = c.get(path)
        expect(r.header("Cache-Control") == "no-store", f"{path}: Cache-Control "
               f"{r.header('Cache-Control')!r}")


@case(BASIC)
def test_chunked_upload_without_content_length_is_accepted(d):
    r = d.client.post("/v1/meshes", M.icosphere(3), "model/obj", chunked=True)
    expect(r.status == 201 and r.json["vertices"] == 642, r.brief())


# ---- clients that misbehave: after each the runner checks /v1/health ----

@case(BASIC)
def test_truncated_upload_client_closes_mid_body(d):
    c = d.client
    before = health(c)["meshes_stored"]
    body = M.icosphere(3).encode()
    for close in (lambda s: s.close(), rst_close):
        s = raw_connect(d.port)
        s.sendall(b"POST /v1/meshes HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: model/obj\r\n"
                  b"Content-Length: %d\r\n\r\n" % len(body) + body[: len(body) // 3])
        time.sleep(0.1)
        close(s)
        s = raw_connect(d.port)  # chunked, stops without the last chunk
        s.sendall(b"POST /v1/meshes HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: model/obj\r\n"
                  b"Transfer-Encoding: chunked\r\n\r\n" + b"%x\r\n" % 5000 + body[:5000] + b"\r\n")
        time.sleep(0.1)
        close(s)
    time.sleep(0.3)
    expect(health(c)["meshes_stored"] == before, "a truncated upload was stored")
    expect(upload(c, body)["vertices"] == 642, "upload after truncated ones")


@case(BASIC)
def test_client_disconnects_mid_download(d):
    c = d.client
    mesh = upload(c, fan_small())["id"]
    for fmt in ["json", "obj", "ply"]:
        for close in (lambda s: s.close(), rst_close):
            s = raw_connect(d.port)
            s.sendall(f"GET /v1/meshes/{mesh}/data?format={fmt} HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n"
                      .encode())
            got = s.recv(4096)
            expect(got.startswith(b"HTTP/1.1 200"), f"{fmt}: {got[:100]!r}")
            close(s)
    r = c.get(f"/v1/meshes/{mesh}/data?format=json", timeout=60)
    expect(r.status == 200 and r.json["vertex_count"] == fan_sizes()[1] + 2,
           "full download after aborted ones")
    c.delete(f"/v1/meshes/{mesh}")


@case(BASIC)
def test_oversized_headers_are_refused_and_the_daemon_keeps_serving(d):
    for what, req in [
            ("100 KB header", b"GET /v1/health HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Big: " + b"a" * 102400 +
             b"\r\n\r\n"),
            ("100 KB request target", b"GET /v1/meshes/" + b"a" * 102400 +
             b" HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n"),
            ("2000 headers", b"GET /v1/health HTTP/1.1\r\nHost: 127.0.0.1\r\n" +
             b"".join(b"X-H%d: %s\r\n" % (i, b"v" * 40) for i in range(2000)) + b"\r\n")]:
        s = raw_connect(d.port)
        send_all_tolerant(s, req)
        r = read_response(s, timeout=10)
        s.close()
        expect(r is None or r.status in (400, 413, 414, 431),
               f"{what}: want 431 or a closed connection; got {r and r.brief()}")


@case(BASIC)
def test_malformed_http_does_not_wedge_the_daemon(d):
    for what, req in [("garbage request line", b"GARBAGE\r\n\r\n"),
                      ("binary junk", bytes(range(256)) * 8),
                      ("bad Content-Length", b"POST /v1/meshes HTTP/1.1\r\nHost: 127.0.0.1\r\n"
                       b"Content-Length: abc\r\n\r\nv 0 0 0\n"),
                      ("negative Content-Length", b"POST /v1/meshes HTTP/1.1\r\nHost: 127.0.0.1\r\n"
                       b"Content-Length: -5\r\n\r\n"),
                      ("two Content-Lengths", b"POST /v1/meshes HTTP/1.1\r\nHost: 127.0.0.1\r\n"
                       b"Content-Length: 5\r\nContent-Length: 500\r\n\r\nv 0 0"),
                      ("HTTP/9", b"GET /v1/health HTTP/9.9\r\nHost: 127.0.0.1\r\n\r\n")]:
        s = raw_connect(d.port)
        send_all_tolerant(s, req)
        r = read_response(s, timeout=5)
        s.close()
        expect(r is None or 400 <= r.status < 600, f"{what}: {r and r.brief()}")
        expect(d.client.health().status == 200, f"health after {what}")
    s = raw_connect(d.port)  # no Host: RFC 9112 wants 400, but any answer will do here
    s.sendall(b"GET /v1/health HTTP/1.1\r\n\r\n")
    read_response(s, timeout=5)
    s.close()


@case(BASIC)
def test_pipelined_requests_are_answered_in_order(d):
    s = raw_connect(d.port)
    s.sendall(b"GET /v1/health HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\nGET /v1/ready HTTP/1.1\r\nHost: 127.0.0.1\r\n"
              b"\r\nGET /v1/nope HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n")
    data = b""
    s.settimeout(10)
    try:
        while True:
            chunk = s.recv(65536)
            if not chunk:
                break
            data += chunk
    except socket.timeout:
        pass
    s.close()
    codes = re.findall(rb"HTTP/1\.1 (\d{3})", data)
    expect(codes == [b"200", b"200", b"404"], f"pipelined statuses {codes}")


@case(BASIC)
def test_many_idle_connections_do_not_block_requests(d):
    socks = [raw_connect(d.port) for _ in range(64)]
    try:
        t0 = time.monotonic()
        for _ in range(5):
            expect(d.client.health(timeout=3).status == 200, "health with 64 idle connections")
        expect(time.monotonic() - t0 < 3, f"5 health requests took {time.monotonic() - t0:.1f}s")
    finally:
        for s in socks:
            s.close()


@case(BASIC)
def test_curl_scripts_upload_job_and_process(d):
    if shutil.which("curl") is None:
        raise Skip("curl is not installed")
    env = dict(os.environ, MESHD_URL=d.client.base)
    env.pop("MESHD_TOKEN", None)
    src = os.path.join(TMP, "octa.obj")
    with open(src, "w") as f:
        f.write(M.OCTAHEDRON)
    bad = os.path.join(TMP, "bad.obj")
    with open(bad, "w") as f:
        f.write(BAD_OBJS[0][1])
    sh = os.path.join(ROOT, "clients", "curl")

    def run(script, *args, **kw):
        p = subprocess.run(["sh", os.path.join(sh, script), *args], capture_output=True,
                           text=True, env=kw.get("env", env), timeout=60)
        return p.returncode, p.stdout, p.stderr

    rc, out, err = run("upload.sh", src)
    expect(rc == 0 and HEX32.match(out.strip()), f"upload.sh: rc {rc}, {out!r}, {err!r}")
    expect(d.client.get(f"/v1/meshes/{out.strip()}").status == 200, "uploaded mesh")
    for fmt in ["json", "ply", "obj"]:
        dst = os.path.join(TMP, f"job-out.{fmt}")
        rc, out, err = run("job.sh", src, "curvature", dst, "method=cotan", "fit_rings=3")
        expect(rc == 0 and os.path.exists(dst), f"job.sh {fmt}: rc {rc}, {out!r}, {err!r}")
        data = open(dst, "rb").read()
        if fmt == "json":
            j = json.loads(data)
            expect(j["vertex_count"] == 6 and "mean_curvature" in j["fields"], sorted(j))
        elif fmt == "ply":
            expect(M.ply_element_count(M.ply_header(data) or [], "vertex") == 6, data[:200])
        else:
            expect(M.obj_counts(data.decode()) == (6, 8), data[:200])
        jid = [w for w in (out + err).split() if HEX32.match(w)]
        expect(jid, f"job.sh printed no job id: {out!r} {err!r}")
    dst = os.path.join(TMP, "proc-out.json")
    rc, out, err = run("process.sh", src, "curvature", dst, "method=cotan")
    expect(rc == 0 and json.loads(open(dst).read())["vertex_count"] == 6,
           f"process.sh: rc {rc}, {out!r}, {err!r}")
    rc, out, err = run("upload.sh", bad)
    expect(rc != 0 and "line 4" in err, f"upload.sh bad: rc {rc}, {err!r}")
    rc, out, err = run("process.sh", src, "curvature", dst, "fit_rings=9")
    expect(rc != 0 and "fit_rings" in err, f"process.sh fit_rings=9: rc {rc}, {err!r}")
    rc, out, err = run("job.sh", src, "frobnicate", dst)
    expect(rc != 0 and "frobnicate" in err, f"job.sh frobnicate: rc {rc}, {err!r}")
    down = dict(env, MESHD_URL=f"http://127.0.0.1:{free_port()}")
    rc, out, err = run("upload.sh", src, env=down)
    expect(rc != 0 and err.strip(), f"upload.sh to a closed port: rc {rc}, {err!r}")


# ================================================================================
# long: jobs that run for seconds (the fan), a small queue
# ================================================================================

LONG = group("long", args=["--workers", "2", "--queue", "4", "--max-upload-mb", "64",
                           "--job-timeout", "60"])
SLOW = {"method": "fit", "fit_rings": 4}


@case(LONG)
def test_progress_stays_in_0_1_and_grows_while_running(d):
    c = d.client
    mesh = upload(c, fan(), where="fan upload")["id"]
    CTX["fan"] = mesh
    job = submit(c, mesh, SLOW)
    seen = []
    done = poll_job(c, job["id"], timeout=90, interval=0.05, seen=seen)
    expect(done["status"] == "succeeded", done)
    CTX["long_done"] = done["id"]
    progress = [j["progress"] for _, j in seen]
    expect(all(isinstance(p, (int, float)) and 0 <= p <= 1 for p in progress),
           f"progress outside [0, 1]: {[p for p in progress if not 0 <= p <= 1][:5]}")
    expect(all(a <= b for a, b in zip(progress, progress[1:])), f"progress went down: {progress}")
    running = [j for _, j in seen if j["status"] == "running"]
    expect(running, "never saw the job running")
    expect(all(isinstance(j["stage"], str) and j["stage"] for j in running),
           f"running without a stage: {[j['stage'] for j in running if not j['stage']][:3]} of {len(running)}")
    stuck, since, last = 0.0, None, None
    for t, j in seen:
        if j["status"] != "running":
            continue
        if last is None or j["progress"] != last:
            since, last = t, j["progress"]
        stuck = max(stuck, t - since)
    expect(stuck < 2.0, f"while running, the progress stayed at one value for {stuck:.1f}s "
           "(a long loop that does not report)")
    inner = sorted({round(j["progress"], 3) for j in running if 0 < j["progress"] < 1})
    expect(len(inner) >= 3, f"over a {len(running) * 0.05:.1f}s run, the progress took only "
           f"these values strictly between 0 and 1: {inner}")


def _fill(c):
    """Two running fan jobs and a full queue of four; CTX['fill'] = (running, queued)."""
    if "fan" not in CTX:
        CTX["fan"] = upload(c, fan())["id"]
    running = [submit(c, CTX["fan"], SLOW)["id"] for _ in range(2)]
    for jid in running:
        wait_status(c, jid, ("running",) + FINAL, timeout=20)
    queued = [submit(c, CTX["fan"], SLOW, where=f"queued job {i}") for i in range(4)]
    for j in queued:
        expect(j["status"] == "queued", f"with both workers busy, a new job is {j['status']}")
    CTX["fill"] = (running, [j["id"] for j in queued])
    return CTX["fill"]


@case(LONG)
def test_queue_full_is_429_with_retry_after(d):
    c = d.client
    _fill(c)
    h = health(c)
    expect(h["queue_depth"] == 4 and h["queue_capacity"] == 4 and h["jobs_running"] == 2, h)
    r = c.post_json("/v1/jobs", {"mesh": CTX["fan"], "operation": "curvature"})
    expect_problem(r, 429, "queue-full", where="7th job")
    ra = r.header("Retry-After")
    expect(ra is not None and ra.isdigit() and int(ra) >= 1, f"Retry-After {ra!r}")
    # estimated from the queue and the jobs' durations: with nothing finished yet, from how
    # long the running ones have run (issue 18, 13: it said 1 whatever the queue held)
    time.sleep(1.6)
    if health(c)["jobs_running"] == 2:
        r = c.post_json("/v1/jobs", {"mesh": CTX["fan"], "operation": "curvature"})
        ra = r.header("Retry-After") or ""
        expect(r.status == 429 and ra.isdigit() and int(ra) >= 3,
               f"Retry-After {ra!r} with 4 queued behind 2 jobs running for 1.6 s on 2 workers")
    r = c.post("/v1/process?operation=curvature", M.OCTAHEDRON, "model/obj")
    expect_problem(r, 429, "queue-full", where="/v1/process with a full queue")
    expect((r.header("Retry-After") or "").isdigit(), f"process Retry-After "
           f"{r.header('Retry-After')!r}")


@case(LONG)
def test_ready_is_503_queue_full_while_the_queue_is_full(d):
    if "fill" not in CTX:
        raise Skip("needs the filled queue of the 429 test")
    r = d.client.get("/v1/ready")
    expect_problem(r, 503, "queue-full", where="/v1/ready with a full queue",
                   table_status=False)
    expect((r.header("Retry-After") or "").isdigit(), f"Retry-After {r.header('Retry-After')!r}")


@case(LONG)
def test_cancel_queued_job_is_200_canceled_at_once(d):
    if "fill" not in CTX:
        raise Skip("needs the filled queue of the 429 test")
    c = d.client
    jid = CTX["fill"][1][0]
    r = c.delete(f"/v1/jobs/{jid}")
    expect(r.status == 200, f"DELETE queued: {r.brief()}")
    job = r.json
    expect(job["status"] == "canceled", f"status after DELETE of a queued job: {job['status']}")
    expect_problem_object(job["error"], "job-canceled", 409, "canceled job error")
    expect(job["result"] is None and job["finished_at"] is not None, job)
    expect(c.get(f"/v1/jobs/{jid}").json["status"] == "canceled", "GET after cancel")
    expect(health(c)["queue_depth"] == 3, "queue depth after one cancel")
    CTX["refill"] = submit(c, CTX["fan"], SLOW, where="a job in the freed slot")["id"]


@case(LONG)
def test_cancel_finished_job_is_409(d):
    c = d.client
    if "fill" in CTX:
        jid = CTX["fill"][1][0]
        expect_problem(c.delete(f"/v1/jobs/{jid}"), 409, "conflict", where="DELETE canceled job")
    if "long_done" not in CTX:
        raise Skip("needs the succeeded job of the progress test")
    r = c.delete(f"/v1/jobs/{CTX['long_done']}")
    expect_problem(r, 409, "conflict", where="DELETE succeeded job")
    expect(c.get(f"/v1/jobs/{CTX['long_done']}").json["status"] == "succeeded", "still succeeded")


@case(LONG)
def test_cancel_running_job_reaches_canceled_quickly(d):
    if "fill" not in CTX:
        raise Skip("needs the running jobs")
    c = d.client
    running, queued = CTX["fill"]
    jid = running[0]
    cur = c.get(f"/v1/jobs/{jid}").json
    if cur["status"] == "running":  # well into its run, not in its first setup stages
        time.sleep(max(0.0, ts(cur["started_at"]) + 1.5 - time.time()))
        cur = c.get(f"/v1/jobs/{jid}").json
    if cur["status"] != "running":
        raise Failure(f"the first fan job is already {cur['status']} (the machine is faster "
                      "than the calibration thought: set MESHD_API_FAN higher)")
    bound = cancel_bound(cur)
    t0 = time.monotonic()
    r = c.delete(f"/v1/jobs/{jid}")
    expect(r.status == 202, f"DELETE running: {r.brief()}")
    expect(r.json["status"] in ("running", "canceled"), r.json)
    job = poll_job(c, jid, timeout=90, interval=0.02)
    took = time.monotonic() - t0
    expect(job["status"] == "canceled", f"running job ended {job['status']}")
    expect_problem_object(job["error"], "job-canceled", 409, "canceled running job")
    expect(job["result"] is None, job)
    expect(took <= bound, f"a running job took {took:.1f}s to stop after DELETE "
           f"(want <= {bound:.1f}s); started {job['started_at']}, DELETE in stage "
           f"{cur.get('stage')!r} at progress {cur.get('progress')}, finished "
           f"{job['finished_at']}")


@case(LONG)
def test_drain_the_long_queue(d):
    """Not a contract check: cancels what the tests above left, so the next run quickly."""
    if "fill" not in CTX:
        raise Skip("nothing to drain")
    c = d.client
    running, queued = CTX["fill"]
    ids = running[1:] + queued[1:] + ([CTX["refill"]] if "refill" in CTX else [])
    for jid in ids:
        r = c.delete(f"/v1/jobs/{jid}")
        expect(r.status in (200, 202, 409), f"DELETE {jid}: {r.brief()}")
    for jid in ids:
        poll_job(c, jid, timeout=90)
    h = health(c)
    expect(h["queue_depth"] == 0 and h["jobs_running"] == 0, h)


@case(LONG)
def test_deleting_a_mesh_lets_its_running_job_finish(d):
    c = d.client
    mesh = upload(c, fan_small())["id"]
    job = submit(c, mesh, SLOW)
    wait_status(c, job["id"], ("running",) + FINAL)
    r = c.delete(f"/v1/meshes/{mesh}")
    expect(r.status == 204, r.brief())
    done = poll_job(c, job["id"], timeout=60)
    expect(done["status"] == "succeeded", f"job on a deleted mesh: {done['status']} "
           f"{done.get('error')}")
    expect(c.get(f"/v1/meshes/{done['result']['mesh']}").status == 200, "its result")


@case(LONG)
def test_waiting_process_requests_hold_no_http_thread(d):
    c = d.client
    body = fan_small()
    results = []

    def one():
        try:
            results.append(c.post("/v1/process?operation=curvature&method=fit&fit_rings=4"
                                  "&format=ply", body, "model/obj", timeout=120))
        except Exception as e:
            results.append(e)
    threads = [threading.Thread(target=one) for _ in range(6)]
    for t in threads:
        t.start()
    wait_until(lambda: health(c)["jobs_running"] == 2, 20, what="two /v1/process jobs running")
    slow = []
    for _ in range(10):
        t0 = time.monotonic()
        r = c.health(timeout=5)
        slow.append(time.monotonic() - t0)
        expect(r.status == 200, r.brief())
        time.sleep(0.05)
    expect(max(slow) < 1.0, f"with 6 /v1/process requests waiting, health took up to "
           f"{max(slow):.2f}s")
    for t in threads:
        t.join(150)
    codes = [r.status if hasattr(r, "status") else repr(r) for r in results]
    expect(all(x in (200, 429) for x in codes) and codes.count(200) >= 4,
           f"/v1/process answers: {codes}")


# ================================================================================
# timeout and expiry
# ================================================================================

TIMEOUT = group("timeout", args=["--workers", "1", "--job-timeout", "1", "--result-ttl", "2",
                                 "--max-upload-mb", "64"])


@case(TIMEOUT)
def test_meshes_and_jobs_expire_after_result_ttl(d):
    c = d.client
    base = health(c)  # the group's first test: nothing stored yet
    lone = upload(c, M.OCTAHEDRON)["id"]
    mesh = upload(c, M.OCTAHEDRON)["id"]
    job = run_job(c, mesh, {"method": "cotan"})
    expect(job["status"] == "succeeded", job)
    res = job["result"]["mesh"]
    paths = [f"/v1/meshes/{lone}", f"/v1/meshes/{mesh}", f"/v1/jobs/{job['id']}",
             f"/v1/meshes/{res}", f"/v1/meshes/{res}/data"]
    time.sleep(2 + 1.5)  # --result-ttl 2, untouched meanwhile
    live = {p: c.get(p).status for p in paths}
    expect(all(v == 404 for v in live.values()), f"3.5 s after, with --result-ttl 2: {live}")
    for p in paths:
        expect_problem(c.get(p), 404, "not-found", where=f"{p} after expiry")
    h = health(c)
    expect(h["meshes_stored"] == base["meshes_stored"] and
           h["bytes_stored"] == base["bytes_stored"], f"store {base} -> {h}")


@case(TIMEOUT)
def test_job_over_job_timeout_fails_with_job_timeout(d):
    c = d.client
    mesh = upload(c, fan())["id"]
    job = poll_job(c, submit(c, mesh, SLOW)["id"], timeout=90)
    expect(job["status"] == "failed", f"a job over --job-timeout ended {job['status']}")
    expect_problem_object(job["error"], "job-timeout", 504, "timed-out job")
    ran = ts(job["finished_at"]) - ts(job["started_at"])
    expect(ran <= 1 + 1.5, f"--job-timeout 1 but the job ran {ran:.2f}s before it was stopped")


@case(TIMEOUT)
def test_process_over_job_timeout_is_504(d):
    r = d.client.post("/v1/process?operation=curvature&method=fit&fit_rings=4", fan(),
                      "model/obj", timeout=90)
    expect_problem(r, 504, "job-timeout", where="/v1/process over --job-timeout")
    jid = r.header("X-Meshd-Job")
    expect(jid and HEX32.match(jid) and r.header("Location") == f"/v1/jobs/{jid}",
           f"a failed /v1/process answer has X-Meshd-Job {jid!r}, Location "
           f"{r.header('Location')!r}")
    job = d.client.get(f"/v1/jobs/{jid}").json
    expect(job["status"] == "failed" and job["error"]["type"].endswith(":job-timeout"), job)


@case(TIMEOUT)
def test_reading_a_mesh_does_not_extend_its_ttl(d):
    """http.md: meshes are forgotten S seconds after they were created (uploads: after their
    last use by a job). A GET is not a use by a job."""
    c = d.client
    facts = upload(c, M.OCTAHEDRON)
    t0 = time.monotonic()
    statuses = []
    while time.monotonic() - t0 < 2 + 1.5:
        r = c.get(f"/v1/meshes/{facts['id']}")
        statuses.append((round(time.monotonic() - t0, 1), r.status,
                         r.json.get("expires_at") if r.status == 200 else None))
        time.sleep(0.25)
    late = [x for x in statuses if x[0] >= 2 + 0.5 and x[1] == 200]
    if late:
        raise Failure(f"upload created {facts['created_at']}, expires_at "
                      f"{facts['expires_at']} (--result-ttl 2) still served {late[-1][0]}s "
                      f"later while being read every 0.25 s; expires_at moved to {late[-1][2]}")


# ================================================================================
# limits: --max-upload-mb 1 --max-vertices 100
# ================================================================================

LIMITS = group("limits", args=["--max-upload-mb", "1", "--max-vertices", "100"])
MIB = 1024 * 1024


@case(LIMITS)
def test_413_from_content_length_before_the_body_is_sent(d):
    # with Expect: 100-continue the client waits: 413 at once, no 100 Continue, no body read
    for path in ["/v1/meshes", "/v1/process?operation=curvature"]:
        s = raw_connect(d.port)
        s.sendall(f"POST {path} HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: model/obj\r\n"
                  f"Content-Length: {2 * MIB}\r\nExpect: 100-continue\r\n\r\n".encode())
        r = read_response(s, timeout=5, method="POST", path=path)
        s.close()
        expect(r is not None, f"{path}: no answer to a 2 MiB Content-Length within 5s "
               "without sending the body")
        expect_problem(r, 413, "payload-too-large", where=f"{path} Content-Length 2 MiB, Expect")


@case(LIMITS)
def test_413_is_readable_by_clients_that_send_the_whole_body_first(d):
    # issue 18, item 13: Python's http.client sends the body before it reads; the 413 came
    # before the body and the connection closed under it (a broken pipe, no answer). A
    # refused body up to 64 MiB is read and dropped, then answered
    import http.client
    for path in ["/v1/meshes", "/v1/process?operation=curvature", "/v1/no-such-route"]:
        conn = http.client.HTTPConnection("127.0.0.1", d.port, timeout=20)
        try:
            conn.request("POST", path, body=b"v 0 0 0\n" * (2 * MIB // 8), headers={"Content-Type": "model/obj"})
            r = conn.getresponse()
            status, body = r.status, r.read()
        except OSError as e:
            raise Failure(f"POST {path} with a 2 MiB body over the 1 MiB limit: {e!r} instead of the 413")
        finally:
            conn.close()
        expect(status == 413 and b"payload-too-large" in body, f"POST {path}: {status} {body[:100]!r}")


@case(LIMITS)
def test_413_while_streaming_a_chunked_body(d):
    line = b"# " + b"x" * 1000 + b"\n"
    for path in ["/v1/meshes", "/v1/process?operation=curvature"]:
        s = raw_connect(d.port)
        s.sendall(f"POST {path} HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: model/obj\r\n"
                  "Transfer-Encoding: chunked\r\n\r\n".encode())
        sent = 0
        t0 = time.monotonic()
        while sent < 4 * MIB and time.monotonic() - t0 < 10:
            chunk = line * 64
            if not send_all_tolerant(s, b"%x\r\n" % len(chunk) + chunk + b"\r\n"):
                break
            sent += len(chunk)
        send_all_tolerant(s, b"0\r\n\r\n")
        r = read_response(s, timeout=5, method="POST", path=path)
        s.close()
        expect(r is not None, f"{path}: no answer after streaming {sent} bytes chunked")
        expect_problem(r, 413, "payload-too-large", where=f"{path} chunked, {sent} bytes sent")


@case(LIMITS)
def test_exactly_the_upload_limit_is_accepted(d):
    body = M.OCTAHEDRON.encode()
    pad = MIB - len(body) - 1
    body = body + b"#" + b" " * (pad - 1) + b"\n"
    expect(len(body) == MIB, len(body))
    r = d.client.post("/v1/meshes", body, "model/obj")
    expect(r.status == 201, f"a body of exactly 1 MiB with --max-upload-mb 1: {r.brief()}")
    s = raw_connect(d.port)
    send_all_tolerant(s, b"POST /v1/meshes HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: model/obj\r\n"
                      b"Content-Length: %d\r\n\r\n" % (MIB + 1) + body + b"\n")
    r = read_response(s, timeout=5, method="POST", path="/v1/meshes")
    s.close()
    expect(r is not None, "no answer to a body of 1 MiB + 1 byte")
    expect_problem(r, 413, "payload-too-large", where="1 MiB + 1 byte")


@case(LIMITS)
def test_over_max_vertices_is_413_mesh_too_large(d):
    r = d.client.post("/v1/meshes", M.grid(9), "model/obj")  # 100 vertices: at the limit
    expect(r.status == 201 and r.json["vertices"] == 100, f"100 vertices: {r.brief()}")
    for what, body in [("121 vertices", M.grid(10)), ("162 vertices", M.icosphere(2))]:
        expect_problem(d.client.post("/v1/meshes", body, "model/obj"), 413, "mesh-too-large",
                       where=what)
        r = d.client.post("/v1/process?operation=curvature", body, "model/obj")
        expect_problem(r, 413, "mesh-too-large", where=f"process {what}")


# ================================================================================
# auth (with CORS, to check that preflights need no token)
# ================================================================================

TOKEN = "s3cret-Token_123"


def _auth_setup(g):
    path = os.path.join(TMP, "token")
    with open(path, "w") as f:
        f.write(TOKEN + "\n")  # as `echo TOKEN > file` writes it
    os.chmod(path, 0o600)
    g.args = ["--token-file", path, "--cors-origin", "https://app.example"]


AUTH = group("auth", token=TOKEN, setup=_auth_setup)
PROTECTED = [("GET", "/v1/operations"), ("POST", "/v1/meshes"), ("GET", "/v1/meshes/ID"),
             ("GET", "/v1/meshes/ID/data"), ("DELETE", "/v1/meshes/ID"), ("POST", "/v1/jobs"),
             ("GET", "/v1/jobs/ID"), ("DELETE", "/v1/jobs/ID"),
             ("POST", "/v1/process?operation=curvature")]


def _protected(d):
    c = d.client
    if "auth_mesh" not in CTX:
        mesh = upload(c, M.OCTAHEDRON)["id"]
        CTX["auth_mesh"] = mesh
        CTX["auth_job"] = submit(c, mesh)["id"]
    for method, path in PROTECTED:
        real = CTX["auth_job"] if "/jobs/" in path else CTX["auth_mesh"]
        yield method, path.replace("ID", real)


@case(AUTH)
def test_check_order_404_then_401_then_405(d):
    c = d.client
    mesh = upload(c, M.OCTAHEDRON)["id"]
    for method, path in [("GET", "/v1/nope"), ("GET", "/v1/meshes/xyz"),
                         ("DELETE", f"/v1/jobs/{mesh.upper()}")]:
        expect_problem(c.request(method, path, token=False), 404, "not-found",
                       where=f"{method} {path} without a token (404 comes before auth)")
    r = c.request("PUT", f"/v1/meshes/{mesh}", body=b"", token=False)
    expect_problem(r, 401, "unauthorized", where="PUT without a token (401 before 405)")
    r = c.request("PUT", f"/v1/meshes/{mesh}", body=b"")
    expect_problem(r, 405, "method-not-allowed", where="PUT with the token")


@case(AUTH)
def test_missing_token_is_401_with_www_authenticate(d):
    for method, path in _protected(d):
        body = M.OCTAHEDRON if method == "POST" else None
        r = d.client.request(method, path, body=body, token=False,
                             headers={"Content-Type": "model/obj"} if body else None)
        expect_problem(r, 401, "unauthorized", where=f"{method} {path} without a token")
        expect((r.header("WWW-Authenticate") or "").startswith("Bearer"),
               f"{method} {path}: WWW-Authenticate {r.header('WWW-Authenticate')!r}")
        expect(r.header("Access-Control-Allow-Origin") == "https://app.example",
               f"{method} {path}: a 401 without CORS headers cannot be read by the browser")


@case(AUTH)
def test_wrong_token_is_401(d):
    wrong = ["Bearer nope", f"Bearer {TOKEN[:-1]}", f"Bearer {TOKEN}x", f"Bearer  {TOKEN}x",
             "Bearer", "Bearer ", f"Basic {TOKEN}", TOKEN, f"Bearer {TOKEN.upper()}",
             f"Token {TOKEN}", f"Bearer {TOKEN},{TOKEN}"]
    for value in wrong:
        for method, path in [("GET", "/v1/operations"), ("GET", f"/v1/meshes/{random_id()}")]:
            r = d.client.request(method, path, headers={"Authorization": value}, token=False)
            expect_problem(r, 401, "unauthorized", where=f"Authorization {value!r}")


@case(AUTH)
def test_bearer_scheme_is_case_insensitive(d):
    for value in [f"bearer {TOKEN}", f"BEARER {TOKEN}", f"Bearer   {TOKEN}"]:
        r = d.client.request("GET", "/v1/operations", headers={"Authorization": value}, token=False)
        expect(r.status == 200, f"Authorization {value!r}: {r.brief()}")


@case(AUTH)
def test_no_token_is_refused_before_the_body(d):
    # the headers decide: no 100 Continue and no body read for a request that will be 401
    s = raw_connect(d.port)
    s.sendall(b"POST /v1/meshes HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: model/obj\r\n"
              b"Content-Length: 200000000\r\nExpect: 100-continue\r\n\r\n")
    r = read_response(s, timeout=5)
    s.close()
    expect(r is not None and r.status == 401, f"POST without a token, before its body: {r and r.brief()}")
    s = raw_connect(d.port)
    s.sendall(b"PUT /v1/meshes HTTP/1.1\r\nHost: 127.0.0.1\r\nAuthorization: Bearer " + TOKEN.encode()
              + b"\r\nContent-Length: 200000000\r\nExpect: 100-continue\r\n\r\n")
    r = read_response(s, timeout=5)
    s.close()
    expect(r is not None and r.status == 405, f"PUT, before its body: {r and r.brief()}")


@case(AUTH)
def test_401_is_readable_by_clients_that_send_the_whole_body_first(d):
    # the refusal of a body that is sent without waiting comes after the body, dropped
    # unread (issue 18, items 5 and 13): the daemon keeps none of it in memory
    import http.client
    conn = http.client.HTTPConnection("127.0.0.1", d.port, timeout=20)
    try:
        conn.request("POST", "/v1/meshes", body=b"v 0 0 0\n" * (4 * MIB // 8), headers={"Content-Type": "model/obj"})
        r = conn.getresponse()
        status, body = r.status, r.read()
    except OSError as e:
        raise Failure(f"POST without a token and a 4 MiB body: {e!r} instead of the 401")
    finally:
        conn.close()
    expect(status == 401 and b"unauthorized" in body, f"POST without a token: {status} {body[:100]!r}")


@case(AUTH)
def test_right_token_works(d):
    c = d.client
    expect(c.get("/v1/operations").status == 200, "operations with the token")
    mesh = upload(c, M.OCTAHEDRON)["id"]
    job = run_job(c, mesh)
    expect(job["status"] == "succeeded", job)
    r = c.get(f"/v1/meshes/{job['result']['mesh']}/data?format=json")
    expect(r.status == 200, r.brief())
    r = c.post("/v1/process?operation=curvature", M.OCTAHEDRON, "model/obj")
    expect(r.status == 200, r.brief())
    expect(c.delete(f"/v1/meshes/{mesh}").status == 204, "DELETE with the token")


@case(AUTH)
def test_health_ready_metrics_need_no_token(d):
    for path in ["/v1/health", "/v1/ready", "/metrics"]:
        r = d.client.get(path, token=False)
        expect(r.status == 200, f"{path} without a token: {r.brief()}")
        r = d.client.get(path, token=False, headers={"Authorization": "Bearer wrong"})
        expect(r.status == 200, f"{path} with a wrong token: {r.brief()}")


@case(AUTH)
def test_preflight_needs_no_token(d):
    r = d.client.request("OPTIONS", "/v1/meshes", token=False, headers={
        "Origin": "https://app.example", "Access-Control-Request-Method": "POST",
        "Access-Control-Request-Headers": "authorization, content-type"})
    expect(r.status == 204, f"preflight without a token: {r.brief()}")


@case(AUTH)
def test_curl_scripts_send_the_token(d):
    if shutil.which("curl") is None:
        raise Skip("curl is not installed")
    src = os.path.join(TMP, "octa-auth.obj")
    with open(src, "w") as f:
        f.write(M.OCTAHEDRON)
    script = os.path.join(ROOT, "clients", "curl", "upload.sh")
    env = dict(os.environ, MESHD_URL=d.client.base, MESHD_TOKEN=TOKEN)
    p = subprocess.run(["sh", script, src], capture_output=True, text=True, env=env, timeout=30)
    expect(p.returncode == 0 and HEX32.match(p.stdout.strip()), f"with MESHD_TOKEN: {p}")
    env.pop("MESHD_TOKEN")
    p = subprocess.run(["sh", script, src], capture_output=True, text=True, env=env, timeout=30)
    expect(p.returncode != 0 and ("401" in p.stderr or "token" in p.stderr.lower()),
           f"without MESHD_TOKEN: rc {p.returncode}, {p.stderr!r}")


# ================================================================================
# CORS
# ================================================================================

ORIGIN = "https://viewer.example.org"
CORS = group("cors", args=["--cors-origin", ORIGIN])


def _expect_cors(r, origin, where):
    expect(r.header("Access-Control-Allow-Origin") == origin,
           f"{where}: Access-Control-Allow-Origin {r.header('Access-Control-Allow-Origin')!r}")
    vary = {v.strip().lower() for h in r.header_all("Vary") for v in h.split(",")}
    expect("origin" in vary, f"{where}: Vary {r.header_all('Vary')}")
    exposed = {v.strip().lower() for h in r.header_all("Access-Control-Expose-Headers")
               for v in h.split(",")}
    expect(EXPOSED <= exposed, f"{where}: Access-Control-Expose-Headers lacks "
           f"{sorted(EXPOSED - exposed)}")


@case(CORS)
def test_cors_headers_on_every_response(d):
    c = d.client
    o = {"Origin": ORIGIN}
    r = c.post("/v1/meshes", M.OCTAHEDRON, "model/obj", headers=o)
    _expect_cors(r, ORIGIN, "201 upload")
    mesh = r.json["id"]
    r = c.post_json("/v1/jobs", {"mesh": mesh, "operation": "curvature"}, headers=o)
    _expect_cors(r, ORIGIN, "202 job")
    poll_job(c, r.json["id"])
    for what, resp in [
            ("health", c.get("/v1/health", headers=o)),
            ("health without Origin", c.get("/v1/health")),
            ("metrics", c.get("/metrics", headers=o)),
            ("mesh data", c.get(f"/v1/meshes/{mesh}/data", headers=o)),
            ("404", c.get("/v1/nope", headers=o)),
            ("405", c.request("PUT", "/v1/health", body=b"", headers=o)),
            ("400", c.post("/v1/jobs", b"{", "application/json", headers=o)),
            ("415", c.post("/v1/meshes", b"x", "image/png", headers=o)),
            ("process", c.post("/v1/process?operation=curvature", M.OCTAHEDRON, "model/obj",
                               headers=o))]:
        _expect_cors(resp, ORIGIN, what)


@case(CORS)
def test_cors_origin_may_change_state_and_others_may_not(d):
    c = d.client
    r = c.post("/v1/meshes", M.OCTAHEDRON, "model/obj", headers={"Origin": ORIGIN})
    expect(r.status == 201, f"upload from --cors-origin: {r.brief()}")
    r = c.post("/v1/meshes", M.OCTAHEDRON, "model/obj", headers={"Origin": "https://other.example"})
    expect_problem(r, 403, "forbidden-origin", where="upload from an origin not configured")
    _expect_cors(r, ORIGIN, "403 forbidden-origin")


@case(CORS)
def test_preflight_is_204_with_methods_headers_and_max_age(d):
    for path, method in [("/v1/meshes", "POST"), (f"/v1/jobs/{random_id()}", "DELETE"),
                         ("/v1/process?operation=curvature", "POST"), ("/v1/health", "GET"),
                         (f"/v1/meshes/{random_id()}/data", "GET")]:
        r = d.client.request("OPTIONS", path, headers={
            "Origin": ORIGIN, "Access-Control-Request-Method": method,
            "Access-Control-Request-Headers": "Authorization, Content-Type"})
        expect(r.status == 204 and r.body == b"", f"OPTIONS {path}: {r.brief()}")
        expect(r.header("Access-Control-Allow-Origin") == ORIGIN, f"OPTIONS {path}: ACAO")
        allowed = {h.strip().lower() for h in (r.header("Access-Control-Allow-Headers") or "").split(",")}
        expect("if-none-match" in allowed, f"OPTIONS {path}: a conditional GET needs If-None-Match "
               f"allowed ({sorted(allowed)})")
        methods = {m.strip().upper() for m in
                   (r.header("Access-Control-Allow-Methods") or "").split(",")}
        expect(method in methods, f"OPTIONS {path}: Allow-Methods "
               f"{r.header('Access-Control-Allow-Methods')!r} lacks {method}")
        hdrs = {h.strip().lower() for h in
                (r.header("Access-Control-Allow-Headers") or "").split(",")}
        expect({"authorization", "content-type"} <= hdrs, f"OPTIONS {path}: Allow-Headers "
               f"{r.header('Access-Control-Allow-Headers')!r}")
        expect(r.header("Access-Control-Max-Age") == "600",
               f"OPTIONS {path}: Max-Age {r.header('Access-Control-Max-Age')!r}")


CORS_STAR = group("cors_star", args=["--cors-origin", "*"])


@case(CORS_STAR)
def test_cors_origin_star(d):
    r = d.client.get("/v1/health", headers={"Origin": "https://anywhere.example"})
    _expect_cors(r, "*", "health with --cors-origin '*'")
    r = d.client.request("OPTIONS", "/v1/jobs", headers={"Origin": "https://x.example",
                                                         "Access-Control-Request-Method": "POST"})
    expect(r.status == 204 and r.header("Access-Control-Allow-Origin") == "*", r.brief())


# ================================================================================
# load: 200 jobs from 16 threads against --workers 2 --queue 8
# ================================================================================

LOAD = group("load", args=["--workers", "2", "--queue", "8", "--result-ttl", "2"])


@case(LOAD)
def test_load_every_202_succeeds_and_every_refusal_is_429(d):
    c = d.client
    base = health(c)
    CTX["load_base"] = base
    mesh = upload(c, M.icosphere(4))["id"]
    lock = threading.Lock()
    accepted, refused, other = [], [], []
    budget = [200]  # jobs to get accepted; a refused one is retried after a short pause
    samples = []
    stop = threading.Event()

    def submitter():
        while True:
            with lock:
                if budget[0] == 0:
                    return
                budget[0] -= 1
            while True:
                try:
                    r = c.post_json("/v1/jobs", {"mesh": mesh, "operation": "curvature",
                                                 "params": {"method": "fit", "fit_rings": 4}})
                except Exception as e:
                    with lock:
                        other.append(repr(e))
                    break
                with lock:
                    if r.status == 202:
                        accepted.append(r.json["id"])
                    elif r.status == 429:
                        refused.append(r)
                    else:
                        other.append(r.brief())
                if r.status != 429 or time.monotonic() - t0 > 60:
                    break
                time.sleep(0.02)  # Retry-After is whole seconds; these jobs take milliseconds

    def monitor():
        while not stop.is_set():
            try:
                r = c.health(timeout=5)
                samples.append(r.json if r.status == 200 else r.brief())
            except Exception as e:
                samples.append(repr(e))
            time.sleep(0.05)
    mon = threading.Thread(target=monitor, daemon=True)  # never holds the run's exit
    mon.start()
    t0 = time.monotonic()
    threads = [threading.Thread(target=submitter) for _ in range(16)]
    for t in threads:
        t.start()
    finals, gone = {}, []

    def sweep():  # --result-ttl 2 forgets a finished job 2 s after it ends: keep up
        with lock:
            pending = [j for j in accepted if j not in finals and j not in gone]
        for jid in pending:
            r = c.get(f"/v1/jobs/{jid}")
            if r.status == 200 and r.json["status"] in FINAL:
                finals[jid] = r.json
            elif r.status == 404:
                gone.append(jid)
            elif r.status != 200:
                other.append(r.brief())
        return pending
    while any(t.is_alive() for t in threads) and time.monotonic() - t0 < 90:
        sweep()
        time.sleep(0.05)
    while sweep() and time.monotonic() - t0 < 90:
        time.sleep(0.05)
    stop.set()
    mon.join()
    expect(not other, f"{len(other)} answers neither 202 nor 429: {other[:3]}")
    expect(len(accepted) == 200, f"only {len(accepted)} of 200 jobs accepted within 60 s "
           f"({len(refused)} refusals)")
    expect(not gone, f"{len(gone)} accepted jobs were 404 before the test saw them final")
    expect(len(finals) == len(accepted), f"{len(accepted) - len(finals)} jobs not final "
           "after 90 s")
    bad = {j: f["status"] for j, f in finals.items() if f["status"] != "succeeded"}
    expect(not bad, f"{len(bad)} accepted jobs did not succeed: {list(bad.items())[:3]}")
    for r in refused:
        expect_problem(r, 429, "queue-full", where="refused under load")
        ra = r.header("Retry-After")
        expect(ra is not None and ra.isdigit(), f"429 without a numeric Retry-After: {ra!r}")
    expect(refused, "200 jobs from 16 threads against --workers 2 --queue 8 were all accepted "
           "at the first try: the queue bound never showed")
    unhealthy = [s for s in samples if not isinstance(s, dict)]
    expect(not unhealthy, f"health failed during the load: {unhealthy[:3]}")
    over = [s for s in samples if s["queue_depth"] > 8 or s["jobs_running"] > 2]
    expect(not over, f"queue_depth > 8 or jobs_running > 2 under load: {over[:2]}")
    s = metrics_samples(c.get("/metrics").text)
    n = metric(s, "meshd_jobs_total", operation="curvature", outcome="succeeded")
    expect(n == len(accepted), f"meshd_jobs_total succeeded {n} != {len(accepted)} accepted")
    CTX["load_jobs"] = accepted
    CTX["load_mesh"] = mesh
    print(f"      load: {len(accepted)} accepted, {len(refused)} refused with 429, "
          f"{time.monotonic() - t0:.1f}s")


@case(LOAD)
def test_load_store_returns_to_baseline_after_result_ttl(d):
    if "load_jobs" not in CTX:
        raise Skip("needs the load test")
    c = d.client
    base = CTX["load_base"]
    t0 = time.monotonic()
    try:
        wait_until(lambda: (lambda h: h["meshes_stored"] == base["meshes_stored"] and
                            h["bytes_stored"] == base["bytes_stored"])(health(c)), 2 + 6,
                   interval=0.2)
    except Failure:
        raise Failure(f"{time.monotonic() - t0:.1f}s after the load, with --result-ttl 2: "
                      f"health {health(c)} vs baseline {base}")
    for jid in CTX["load_jobs"][:5] + CTX["load_jobs"][-5:]:
        expect_problem(c.get(f"/v1/jobs/{jid}"), 404, "not-found", where="expired job")
    expect_problem(c.get(f"/v1/meshes/{CTX['load_mesh']}"), 404, "not-found",
                   where="expired upload")
    s = metrics_samples(c.get("/metrics").text)
    expect(metric(s, "meshd_meshes_stored") == base["meshes_stored"], "meshd_meshes_stored")


# ================================================================================
# configuration: environment twins and bad flags (daemons of their own)
# ================================================================================

CONFIG = group("config", own=True)


@case(CONFIG)
def test_environment_twins_configure_the_daemon(d):
    token = os.path.join(TMP, "env-token")
    with open(token, "w") as f:
        f.write("env-token-42\n")
    port = free_port()
    env = {"MESHD_LISTEN": f"127.0.0.1:{port}", "MESHD_WORKERS": "3", "MESHD_QUEUE": "5",
           "MESHD_CORS_ORIGIN": "https://env.example", "MESHD_TOKEN_FILE": token,
           "MESHD_MAX_UPLOAD_MB": "1", "MESHD_MAX_VERTICES": "100"}
    # no --listen flag: MESHD_LISTEN must be used
    dm = spawn("env", env=env, token="env-token-42", listen=port)
    h = health(dm.client)
    expect(h["workers"] == 3 and h["queue_capacity"] == 5, f"MESHD_WORKERS=3 MESHD_QUEUE=5: {h}")
    r = dm.client.get("/v1/operations", token=False)
    expect(r.status == 401, f"MESHD_TOKEN_FILE: {r.brief()}")
    expect(r.header("Access-Control-Allow-Origin") == "https://env.example", "MESHD_CORS_ORIGIN")
    expect(dm.client.post("/v1/meshes", M.grid(10), "model/obj").status == 413,
           "MESHD_MAX_VERTICES=100")
    stop_clean(dm, "env-configured daemon")
    dm2 = spawn("env-flag", ["--workers", "1"], env={"MESHD_WORKERS": "3"})
    expect(health(dm2.client)["workers"] == 1, "--workers 1 must beat MESHD_WORKERS=3")
    stop_clean(dm2, "daemon with flag and env")


@case(CONFIG)
def test_bad_serve_flags_exit_2_with_a_message(d):
    for args, env, needle in [(["--workers", "abc"], {}, "--workers"),
                              (["--queue", "0"], {}, "--queue"),
                              (["--frobnicate", "1"], {}, "--frobnicate"),
                              (["--job-timeout", "-1"], {}, "--job-timeout"),
                              ([], {"MESHD_QUEUE": "lots"}, "MESHD_QUEUE"),
                              (["--token-file", os.path.join(TMP, "no-such-file")], {},
                               "no-such-file"),
                              (["--listen", "127.0.0.1:notaport"], {}, "listen")]:
        p = subprocess.run([MESHD, "serve", "--listen", f"127.0.0.1:{free_port()}", *args],
                           env=dict(os.environ, **env), capture_output=True, text=True,
                           timeout=10)
        expect(p.returncode == 2 and needle in p.stderr,
               f"serve {args} {env}: rc {p.returncode}, stderr {p.stderr[:300]!r}")


@case(CONFIG)
def test_port_in_use_exits_non_zero(d):
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    s.listen(1)
    port = s.getsockname()[1]
    try:
        p = subprocess.run([MESHD, "serve", "--listen", f"127.0.0.1:{port}"],
                           capture_output=True, text=True, timeout=10)
        expect(p.returncode != 0 and p.stderr.strip(), f"port in use: rc {p.returncode}, "
               f"{p.stderr[:200]!r}")
    except subprocess.TimeoutExpired:
        raise Failure("serve on a port in use kept running for 10s")
    finally:
        s.close()


# ================================================================================
# drain: SIGTERM with work in flight
# ================================================================================

def store_metrics(c):
    r = c.get("/metrics")
    expect(r.status == 200, f"/metrics: {r.brief()}")
    s = metrics_samples(r.body.decode())
    return {k: metric(s, k) for k in ("meshd_stored_bytes", "meshd_stored_budget_bytes",
                                      "meshd_meshes_stored", "process_resident_memory_bytes")}


@case(CONFIG)
def test_allowed_hosts_adds_names_and_star_allows_any(d):
    dm = spawn("hosts", ["--allowed-hosts", "meshd.internal, api.example.com"])
    for host, want in [("meshd.internal", 200), ("API.example.com:443", 200), ("other.example", 421)]:
        r = raw_status(dm.port, f"GET /v1/health HTTP/1.1\r\nHost: {host}\r\n\r\n".encode())
        expect(r is not None and r.status == want, f"--allowed-hosts, Host {host}: {r and r.brief()}")
    stop_clean(dm, "daemon with --allowed-hosts")
    dm = spawn("hosts-any", ["--allowed-hosts", "*"])
    r = raw_status(dm.port, b"GET /v1/health HTTP/1.1\r\nHost: anything.example\r\n\r\n")
    expect(r is not None and r.status == 200, f"--allowed-hosts '*': {r and r.brief()}")
    stop_clean(dm, "daemon with --allowed-hosts *")


@case(CONFIG)
def test_uploads_in_flight_share_one_memory_budget(d):
    # issue 18, item 5: each upload was bounded, all of them together were not (four 200 MiB
    # bodies took the daemon to 768 MB): past --upload-budget-mb a new upload is 503
    # uploads-busy with Retry-After, and the ones in flight go on
    dm = spawn("budget", ["--max-upload-mb", "4", "--upload-budget-mb", "7"])
    body = (M.OCTAHEDRON + "#" + " " * 1000 + "\n").encode()
    body = body * (3 * MIB // len(body))
    held = []
    for i in range(2):  # 2 x 3 MiB in flight: within the 7 MiB
        s = raw_connect(dm.port)
        s.sendall(f"POST /v1/meshes HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: model/obj\r\n"
                  f"Content-Length: {len(body)}\r\n\r\n".encode() + body[:MIB])
        held.append(s)
    time.sleep(0.3)
    r = raw_status(dm.port, f"POST /v1/meshes HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: model/obj\r\n"
                            f"Content-Length: {len(body)}\r\nExpect: 100-continue\r\n\r\n".encode())
    expect(r is not None and r.status == 503, f"a third 3 MiB upload: {r and r.brief()}")
    expect_problem_object(json.loads(r.body), "uploads-busy", 503, "third upload")
    expect(r.header("Retry-After") == "2", f"Retry-After {r.header('Retry-After')!r}")
    for s in held:
        s.sendall(body[MIB:])
        r = read_response(s, timeout=10, method="POST", path="/v1/meshes")
        s.close()
        expect(r is not None and r.status == 201, f"an upload in flight: {r and r.brief()}")
    expect(dm.client.post("/v1/meshes", body, "model/obj").status == 201, "room again")
    stop_clean(dm, "daemon with --upload-budget-mb 7")


@case(CONFIG)
def test_max_stored_mb_refuses_with_507_in_memory(d):
    # issue 18, item 2: without a data dir the meshes held stay within --max-stored-mb;
    # over it uploads and new jobs are 507 insufficient-storage, and /metrics shows it
    dm = spawn("stored-1mb", ["--max-stored-mb", "1", "--workers", "1"])
    c = dm.client
    body = M.icosphere(3)  # 30 KB in memory
    ids, refused = [], None
    for _ in range(100):
        r = c.post("/v1/meshes", body, "model/obj")
        if r.status != 201:
            refused = r
            break
        ids.append(r.json["id"])
    expect(refused is not None and 10 < len(ids) < 40, f"{len(ids)} uploads of 30 KB fit in 1 MiB")
    expect_problem(refused, 507, "insufficient-storage", where="upload over --max-stored-mb")
    expect("--max-stored-mb is 1" in refused.json["detail"], refused.json["detail"])
    m = store_metrics(c)
    expect(m["meshd_stored_budget_bytes"] == 1 << 20, m)
    expect(0 < m["meshd_stored_bytes"] <= 1 << 20 and m["meshd_meshes_stored"] == len(ids), m)
    expect(m["process_resident_memory_bytes"] > 1 << 20, m)
    # a job's result would not fit: refused at once, or failed with the same problem
    r = c.post_json("/v1/jobs", {"mesh": ids[0], "operation": "curvature"})
    if r.status == 202:
        job = poll_job(c, r.json["id"])
        expect(job["status"] == "failed", job["status"])
        expect_problem_object(job["error"], "insufficient-storage", 507, "result over the budget")
    else:
        expect_problem(r, 507, "insufficient-storage", where="job on a full store")
    for i in ids[:8]:
        expect(c.delete(f"/v1/meshes/{i}").status == 204, "delete")
    expect(run_job(c, ids[8], {"method": "cotan"})["status"] == "succeeded", "with room again")
    stop_clean(dm, "daemon with --max-stored-mb 1")


@case(CONFIG)
def test_max_stored_mb_with_a_data_dir_reads_cold_meshes_back(d):
    # with a data dir nothing is refused: the least recently used meshes leave memory and
    # are read back from the disk when used
    ddir = fresh_data_dir("data-budget")
    dm = spawn("stored-dir", ["--max-stored-mb", "1", "--workers", "1"], data_dir=ddir)
    c = dm.client
    bodies = [M.icosphere(3), M.obj_text(*M.icosphere_vf(2))]
    ids = [upload(c, bodies[i % 2], where=f"upload {i}")["id"] for i in range(60)]
    m = store_metrics(c)
    expect(m["meshd_meshes_stored"] == 60, m)
    expect(m["meshd_stored_bytes"] <= (1 << 20) + 40000, f"in memory with 60 meshes of ~30 KB: {m}")
    first = c.get(f"/v1/meshes/{ids[0]}/data?format=obj")
    expect(first.status == 200 and first.body.count(b"\nf ") == 1280, f"the first, read back: {first.brief()}")
    job = run_job(c, ids[1], {"method": "cotan"})
    expect(job["status"] == "succeeded", f"a job on a mesh read back: {job['status']}")
    expect(store_metrics(c)["meshd_stored_bytes"] <= (1 << 20) + 200000, "still within the budget")
    stop_clean(dm, "daemon with --max-stored-mb 1 and a data dir")


@case(CONFIG)
def test_memory_goes_back_to_the_system_when_the_store_empties(d):
    # issue 18, item 4: after a soak that leaves nothing stored, the resident memory was
    # still at its peak (glibc kept the freed memory); now it returns near the start
    if SANITIZED:
        raise Skip("a sanitizer build allocates through ASan: malloc_trim does not apply")
    dm = spawn("rss", ["--workers", "2"])
    c = dm.client
    start = store_metrics(c)["process_resident_memory_bytes"]
    body = M.icosphere(6)  # 41k vertices
    ids = []
    for i in range(16):
        ids.append(upload(c, body, where=f"upload {i}")["id"])
        if i % 4 == 0:
            ids.append(run_job(c, ids[-1], {"method": "cotan"})["result"]["mesh"])
    peak = store_metrics(c)["process_resident_memory_bytes"]
    for i in ids:
        expect(c.delete(f"/v1/meshes/{i}").status == 204, "delete")
    end = store_metrics(c)
    expect(end["meshd_meshes_stored"] == 0, end)
    mib = 1 << 20
    expect(peak - start > 40 * mib, f"the soak grew the daemon: {start / mib:.0f} -> {peak / mib:.0f} MiB")
    back = end["process_resident_memory_bytes"]
    expect(back - start < 0.25 * (peak - start),
           f"resident memory after the store emptied: {back / mib:.0f} MiB (start {start / mib:.0f}, "
           f"peak {peak / mib:.0f})")
    stop_clean(dm, "rss daemon")


DRAIN = group("drain", own=True)


@case(DRAIN)
def test_sigterm_drains_503_then_exits_0(d):
    grace = 1
    dm = spawn("drain", ["--workers", "1", "--queue", "4", "--job-timeout", str(grace),
                         "--max-upload-mb", "64"])
    c = dm.client
    mesh = upload(c, fan())["id"]
    octa = upload(c, M.OCTAHEDRON)["id"]
    a = submit(c, mesh, SLOW)["id"]
    wait_status(c, a, ("running",) + FINAL)
    b = submit(c, octa)["id"]
    answers = []

    def process():
        try:
            answers.append(c.post("/v1/process?operation=curvature", M.OCTAHEDRON, "model/obj",
                                  timeout=60))
        except Exception as e:
            answers.append(e)
    t = threading.Thread(target=process)
    t.start()
    wait_until(lambda: health(c)["queue_depth"] == 2, 10, what="job and /v1/process queued")
    t0 = time.monotonic()
    dm.proc.send_signal(signal.SIGTERM)
    time.sleep(0.2)
    try:
        r = c.get("/v1/ready")
        expect_problem(r, 503, "shutting-down", where="/v1/ready after SIGTERM")
        h = health(c)
        expect(h["draining"] is True, f"health while draining: {h}")
        r = c.post_json("/v1/jobs", {"mesh": octa, "operation": "curvature"})
        expect_problem(r, 503, "shutting-down", where="POST /v1/jobs while draining")
        r = c.post("/v1/process?operation=curvature", M.OCTAHEDRON, "model/obj")
        expect_problem(r, 503, "shutting-down", where="POST /v1/process while draining")
        jb = c.get(f"/v1/jobs/{b}").json
        expect(jb["status"] == "canceled", f"queued job while draining: {jb['status']}")
    except OSError as e:
        raise Failure(f"the daemon stopped answering {time.monotonic() - t0:.2f}s after "
                      f"SIGTERM while a job was still running ({e!r}); http.md says /v1/ready "
                      "turns 503 and new jobs get 503 during the drain")
    t.join(60)
    expect(answers and hasattr(answers[0], "status"), f"the waiting /v1/process got no "
           f"answer: {answers}")
    expect_problem(answers[0], 503, "shutting-down", where="the /v1/process waiting in the "
                   "queue when SIGTERM came")
    try:
        dm.proc.wait(grace + 30)
    except subprocess.TimeoutExpired:
        pass
    took = time.monotonic() - t0
    stop_clean(dm, "drained daemon", expect_running=False)
    limit = grace + CANCEL_WITHIN_S + 1
    expect(took <= limit, f"exited {took:.1f}s after SIGTERM with a job running and "
           f"--job-timeout {grace} (grace {grace} s, then cancel: want <= {limit:.0f}s)")


def slow_socket(port):
    """A raw connection with a small receive buffer, so an answer stays in flight."""
    s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 8192)
    s.settimeout(10)
    s.connect(("127.0.0.1", port))
    return s


@case(DRAIN)
def test_sigterm_finishes_transfers_in_flight(d):
    # issue 18, item 8: SIGTERM cut a download in flight (the HTTP layer stopped 200 ms after
    # the drain began) and closed a half-received upload without an answer: the download
    # finishes, the upload is answered 503 shutting-down, and then the daemon exits 0
    dm = spawn("drain-transfers", ["--workers", "1", "--max-upload-mb", "64"])
    c = dm.client
    mesh = upload(c, M.icosphere(6))["id"]
    result = run_job(c, mesh, {"method": "cotan"})["result"]["mesh"]
    want = c.get(f"/v1/meshes/{result}/data?format=json").body
    expect(len(want) > 4 << 20, f"a large answer to hold in flight: {len(want)} bytes")
    dl = slow_socket(dm.port)
    dl.sendall(f"GET /v1/meshes/{result}/data?format=json HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n".encode())
    got = dl.recv(8192)
    up = raw_connect(dm.port)
    body = M.OCTAHEDRON.encode() * 2000
    up.sendall(f"POST /v1/meshes HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: model/obj\r\n"
               f"Content-Length: {len(body)}\r\n\r\n".encode() + body[:len(body) // 2])
    time.sleep(0.2)
    dm.proc.send_signal(signal.SIGTERM)
    time.sleep(1.0)  # the old daemon had stopped its HTTP layer by now
    try:
        up.sendall(body[len(body) // 2:])
    except OSError as e:
        raise Failure(f"the half-received upload was cut by the drain: {e!r}")
    r = read_response(up, timeout=10, method="POST", path="/v1/meshes")
    up.close()
    expect(r is not None, "the half-received upload got no answer")
    expect_problem_object(json.loads(r.body), "shutting-down", 503, "upload received during the drain")
    try:
        while True:
            chunk = dl.recv(65536)
            if not chunk:
                break
            got += chunk
            time.sleep(0.001)
    except OSError as e:
        raise Failure(f"the download was cut after {len(got)} bytes: {e!r}")
    dl.close()
    head, _, data = got.partition(b"\r\n\r\n")
    expect(head.startswith(b"HTTP/1.1 200") and data == want,
           f"download in flight at the SIGTERM: {len(data)} of {len(want)} bytes")
    try:
        dm.proc.wait(10)
    except subprocess.TimeoutExpired:
        pass
    stop_clean(dm, "daemon drained with transfers in flight", expect_running=False)


@case(DRAIN)
def test_drain_timeout_bounds_a_client_that_never_reads(d):
    dm = spawn("drain-timeout", ["--workers", "1", "--drain-timeout", "1"])
    c = dm.client
    mesh = upload(c, M.icosphere(6))["id"]
    result = run_job(c, mesh, {"method": "cotan"})["result"]["mesh"]
    dl = slow_socket(dm.port)
    dl.sendall(f"GET /v1/meshes/{result}/data?format=json HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n".encode())
    dl.recv(100)
    time.sleep(0.5)
    expect(metric(metrics_samples(c.get("/metrics").body.decode()), "meshd_jobs_running") == 0, "idle")
    t0 = time.monotonic()
    dm.proc.send_signal(signal.SIGTERM)
    try:
        dm.proc.wait(15)
    except subprocess.TimeoutExpired:
        pass
    took = time.monotonic() - t0
    dl.close()
    stop_clean(dm, "daemon with a stuck download", expect_running=False)
    expect(0.9 < took < 5, f"exited {took:.1f} s after SIGTERM with --drain-timeout 1 and a reader "
           "that never reads (it waits for the answer in flight, then cuts it)")


@case(DRAIN)
def test_sigint_exits_0_like_sigterm(d):
    dm = spawn("sigint")
    dm.proc.send_signal(signal.SIGINT)
    try:
        dm.proc.wait(10)
    except subprocess.TimeoutExpired:
        raise Failure("idle daemon still running 10s after SIGINT")
    stop_clean(dm, "SIGINT daemon", expect_running=False)


@case(DRAIN)
def test_signal_right_after_start_exits_0_every_time(d):
    """The daemon must take SIGTERM/SIGINT the moment it answers, in any of its threads."""
    codes = []
    for i in range(10):
        dm = spawn(f"quick-{i}")
        dm.proc.send_signal(signal.SIGTERM if i % 2 else signal.SIGINT)
        try:
            dm.proc.wait(15)
        except subprocess.TimeoutExpired:
            pass
        codes.append(dm.proc.returncode)
        stop_clean(dm, f"daemon {i} signalled at start", expect_running=False) \
            if dm.proc.returncode == 0 else dm.kill()
    expect(all(c == 0 for c in codes), f"exit codes of 10 daemons signalled (INT, TERM, ...) "
           f"as soon as /v1/health answered: {codes} (negative: killed by the signal's default "
           "action, i.e. a thread that does not block it received it)")


# ================================================================================
# restart with --data-dir
# ================================================================================

RESTART = group("restart", own=True)


@case(RESTART)
def test_meshes_and_jobs_survive_a_restart(d):
    ddir = fresh_data_dir("data")
    dm = spawn("data1", ["--workers", "1", "--max-upload-mb", "64"], data_dir=ddir)
    c = dm.client
    facts = upload(c, M.icosphere(2))
    job = run_job(c, facts["id"], {"method": "cotan"})
    expect(job["status"] == "succeeded", job)
    res_facts = c.get(f"/v1/meshes/{job['result']['mesh']}").json
    data = c.get(f"/v1/meshes/{job['result']['mesh']}/data?format=ply").body
    stop_clean(dm, "first daemon")
    dm = spawn("data2", ["--workers", "1", "--max-upload-mb", "64"], data_dir=ddir)
    c = dm.client
    r = c.get(f"/v1/meshes/{facts['id']}")
    expect(r.status == 200, f"upload after restart: {r.brief()}")
    diff = {k: v for k, v in dict_diff(r.json, facts).items() if k != "expires_at"}
    expect(not diff, f"upload facts after restart (after, before): {diff}")
    r = c.get(f"/v1/jobs/{job['id']}")
    expect(r.status == 200 and not dict_diff(r.json, job),
           f"job after restart (after, before): {r.status} {dict_diff(r.json, job)}")
    r = c.get(f"/v1/meshes/{job['result']['mesh']}")
    diff = {k: v for k, v in dict_diff(r.json, res_facts).items() if k != "expires_at"}
    expect(r.status == 200 and not diff, f"result facts after restart (after, before): {diff}")
    r = c.get(f"/v1/meshes/{job['result']['mesh']}/data?format=ply")
    expect(r.status == 200 and r.body == data, "result data differs after restart")
    expect(health(c)["meshes_stored"] >= 2, health(c))
    again = run_job(c, facts["id"], {"method": "cotan"})
    expect(again["status"] == "succeeded", again)
    CTX["restart"] = (dm, ddir)


@case(RESTART)
def test_a_jobs_picture_survives_a_restart(d):
    ddir = fresh_data_dir("data-picture")
    dm = spawn("picture1", ["--workers", "1"], data_dir=ddir)
    job = poll_job(dm.client, submit(dm.client, upload(dm.client, M.icosphere(2))["id"], {}, operation="remesh")["id"])
    before = dm.client.get(job["result"]["picture"]["href"]).body
    stop_clean(dm, "first daemon")
    dm = spawn("picture2", ["--workers", "1"], data_dir=ddir)
    again = dm.client.get(f"/v1/jobs/{job['id']}")
    expect(again.json["result"].get("picture") == job["result"]["picture"], again.json["result"])
    r = dm.client.get(job["result"]["picture"]["href"])
    expect(r.status == 200 and r.body == before and len(before) > 1000, f"the picture after a restart: {r.brief()}")
    stop_clean(dm, "restarted daemon")


@case(RESTART)
def test_a_pipeline_job_survives_a_restart(d):
    ddir = fresh_data_dir("data-steps")
    dm = spawn("steps1", ["--workers", "1"], data_dir=ddir)
    mesh = upload(dm.client, M.icosphere(2))["id"]
    r = dm.client.post_json("/v1/jobs", {"mesh": mesh, "steps": [{"operation": "curvature"},
                                                                 {"operation": "geodesic", "params": {"sources": [3]}}]})
    job = poll_job(dm.client, r.json["id"])
    expect(job["status"] == "succeeded", job["status"])
    stop_clean(dm, "first daemon")
    dm = spawn("steps2", ["--workers", "1"], data_dir=ddir)
    again = dm.client.get(f"/v1/jobs/{job['id']}").json
    expect(not dict_diff(again, job), f"the pipeline job after a restart: {dict_diff(again, job)}")
    stop_clean(dm, "restarted daemon")


@case(RESTART)
def test_jobs_canceled_by_shutdown_stay_canceled_and_broken_records_do_not_count(d):
    # issue 18, item 3: a queued job canceled by SIGTERM is canceled after a restart, not
    # failed as interrupted; a record whose mesh file is gone is not a stored mesh
    ddir = fresh_data_dir("data-drain")
    dm = spawn("data-drain1", ["--workers", "1", "--max-upload-mb", "64"], data_dir=ddir)
    c = dm.client
    mesh = upload(c, fan())["id"]
    a = submit(c, mesh, SLOW)["id"]
    wait_status(c, a, ("running",) + FINAL)
    b = submit(c, mesh, SLOW)["id"]
    expect(c.get(f"/v1/jobs/{b}").json["status"] == "queued", "job b queued at the shutdown")
    other = upload(c, M.OCTAHEDRON)["id"]
    stop_clean(dm, "drained daemon")
    os.unlink(os.path.join(ddir, "meshes", f"{other}.mesh"))
    dm = spawn("data-drain2", ["--workers", "1", "--max-upload-mb", "64"], data_dir=ddir)
    c = dm.client
    # the running one had its grace to finish (it may have); the queued one was canceled
    expect(c.get(f"/v1/jobs/{a}").json["status"] in ("succeeded", "canceled"), "the running job")
    job = c.get(f"/v1/jobs/{b}").json
    expect(job["status"] == "canceled", f"queued job canceled by the shutdown, after a restart: {job['status']}")
    expect_problem_object(job["error"], "job-canceled", 409, "queued job")
    expect_problem(c.get(f"/v1/meshes/{other}"), 404, "not-found", where="a record without its mesh file")
    files = [f for f in os.listdir(os.path.join(ddir, "meshes")) if f.endswith(".mesh")]
    expect(health(c)["meshes_stored"] == len(files),
           f"only the meshes with their file count: {len(files)} files, {health(c)['meshes_stored']} stored")
    stop_clean(dm, "restarted daemon")


def mount_small_tmpfs(path, size="2m"):
    """A tmpfs of that size at path (root only; Skip where mounting is not allowed)."""
    os.makedirs(path, exist_ok=True)
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size},mode=0700", "tmpfs", path],
                       capture_output=True, text=True)
    if r.returncode != 0:
        raise Skip(f"cannot mount a tmpfs here ({r.stderr.strip() or r.returncode})")
    atexit.register(lambda: subprocess.run(["umount", "-l", path], capture_output=True))


def fill_disk(path, leave):
    """Fill the file system of path with one file, then give back `leave` bytes."""
    filler = os.path.join(path, "filler")
    with open(filler, "wb") as f:
        try:
            while True:
                f.write(b"\0" * 65536)
                f.flush()
        except OSError:
            pass
    size = os.path.getsize(filler)
    os.truncate(filler, max(0, size - leave))
    return filler


@case(RESTART)
def test_full_disk_refuses_with_507_and_loses_nothing_acknowledged(d):
    # issue 18, item 1: on a full data dir an upload is 507 insufficient-storage, not 201 with
    # a lost file; a job whose result cannot be written fails with that problem; everything
    # that was acknowledged is there after a restart
    ddir = os.path.join(TMP, "data-full")
    mount_small_tmpfs(ddir)
    dm = spawn("full1", ["--workers", "1"], data_dir=ddir)
    c = dm.client
    body = M.icosphere(3)  # ~40 KB stored
    stored, refused = [], None
    for i in range(200):
        r = c.post("/v1/meshes", body, "model/obj")
        if r.status != 201:
            refused = r
            break
        stored.append(r.json)
    expect(refused is not None and len(stored) > 3, f"{len(stored)} uploads before a refusal")
    expect_problem(refused, 507, "insufficient-storage", where="upload on a full disk")
    expect("No space left" in refused.json["detail"], refused.json["detail"])
    expect(not [f for f in os.listdir(os.path.join(ddir, "meshes")) if f.endswith(".tmp")],
           "temporary files left behind")
    # room for a job record but not for its result
    for _ in range(4):
        expect(c.delete(f"/v1/meshes/{stored.pop()['id']}").status == 204, "delete")
    filler = fill_disk(ddir, 16384)
    job = submit(c, stored[0]["id"], {"method": "cotan"}, where="job on a nearly full disk")
    job = poll_job(c, job["id"])
    expect(job["status"] == "failed", f"job whose result cannot be written: {job['status']}")
    expect_problem_object(job["error"], "insufficient-storage", 507, "job on a full disk")
    expect(health(c)["meshes_stored"] == len(stored), "the failed result is not stored")
    os.unlink(filler)
    again = run_job(c, stored[0]["id"], {"method": "cotan"})
    expect(again["status"] == "succeeded", f"with space again: {again['status']}")
    stop_clean(dm, "daemon on a full disk")
    dm = spawn("full2", ["--workers", "1"], data_dir=ddir)
    c = dm.client
    for facts in stored:
        r = c.get(f"/v1/meshes/{facts['id']}")
        expect(r.status == 200, f"acknowledged upload {facts['id']} after a restart: {r.brief()}")
    r = c.get(f"/v1/meshes/{again['result']['mesh']}/data")
    expect(r.status == 200, f"acknowledged result after a restart: {r.brief()}")
    expect(c.get(f"/v1/jobs/{job['id']}").json["status"] == "failed", "the failed job after a restart")
    stop_clean(dm, "restarted daemon")


@case(RESTART)
def test_job_killed_mid_run_is_failed_job_interrupted(d):
    if "restart" not in CTX:
        ddir = fresh_data_dir("data-kill")
        dm = spawn("data-kill", ["--workers", "1", "--max-upload-mb", "64"], data_dir=ddir)
    else:
        dm, ddir = CTX["restart"]
    c = dm.client
    mesh = upload(c, fan())["id"]
    a = submit(c, mesh, SLOW)["id"]
    wait_status(c, a, ("running",) + FINAL)
    b = submit(c, mesh, SLOW)["id"]
    expect(c.get(f"/v1/jobs/{a}").json["status"] == "running", "job a not running at the kill")
    dm.kill()
    sans = dm.sanitizer_reports()
    expect(not sans, f"sanitizer report before the kill: {sans}")
    dm = spawn("data3", ["--workers", "1", "--max-upload-mb", "64"], data_dir=ddir)
    c = dm.client
    for jid, was in [(a, "running"), (b, "queued")]:
        r = c.get(f"/v1/jobs/{jid}")
        expect(r.status == 200, f"{was} job after SIGKILL + restart: {r.brief()}")
        job = r.json
        expect(job["status"] == "failed", f"{was} job after SIGKILL + restart: {job['status']}")
        expect_problem_object(job["error"], "job-interrupted", 500, f"{was} job")
        expect(job["finished_at"] is not None and job["result"] is None, job)
    expect(c.get(f"/v1/meshes/{mesh}").status == 200, "the upload stored before the kill")
    h = health(c)
    expect(h["queue_depth"] == 0 and h["jobs_running"] == 0, f"after restart: {h}")
    stop_clean(dm, "restarted daemon")


# ================================================================================
# slow clients: started first, checked last, on a daemon of their own
# ================================================================================

SLOW_START = group("slow_clients_start", own=True)
SLOW_END = group("slow_clients_end", own=True)


def _trickle(port, payload, budget, out):
    """Send `payload` one byte per second; out['closed_after'] = when the server hung up."""
    t0 = time.monotonic()
    try:
        s = raw_connect(port, timeout=2)
        i = 0
        while time.monotonic() - t0 < budget:
            try:
                s.send(payload[i % len(payload):i % len(payload) + 1])
                i += 1
                s.settimeout(1.0)
                got = s.recv(4096)
                if got == b"":
                    out["closed_after"] = time.monotonic() - t0
                    return
                out.setdefault("answer", got[:120])
            except socket.timeout:
                continue
            except (BrokenPipeError, ConnectionResetError):
                out["closed_after"] = time.monotonic() - t0
                return
        out["still_open_after"] = time.monotonic() - t0
        s.close()
    except Exception as e:
        out["error"] = repr(e)


@case(SLOW_START)
def test_slow_clients_do_not_block_others(d):
    dm = spawn("slowloris")
    CTX["slow_daemon"] = dm
    CTX["slow"] = []
    for what, payload in [("headers", b"GET /v1/health HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Slow: " +
                           b"a" * 4000),
                          ("body", None)]:
        out = {"what": what}
        if payload is None:  # complete headers, then the body one byte per second
            s = raw_connect(dm.port)
            s.sendall(b"POST /v1/meshes HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: model/obj\r\n"
                      b"Content-Length: 100000\r\n\r\n")
            out["sock"] = s
            t = threading.Thread(target=_trickle_sock, args=(s, M.OCTAHEDRON.encode() * 1000,
                                                              SLOW_CLIENT_BUDGET_S, out),
                                 daemon=True)
        else:
            t = threading.Thread(target=_trickle, args=(dm.port, payload, SLOW_CLIENT_BUDGET_S,
                                                        out), daemon=True)
        t.start()
        CTX["slow"].append((t, out))
    time.sleep(2.5)
    for _ in range(5):
        t0 = time.monotonic()
        expect(dm.client.health(timeout=3).status == 200, "health beside slow clients")
        expect(time.monotonic() - t0 < 1, "health slow beside slow clients")
    CTX["slow_t0"] = time.monotonic()


def _trickle_sock(s, payload, budget, out):
    t0 = time.monotonic()
    i = 0
    s.settimeout(1.0)
    while time.monotonic() - t0 < budget:
        try:
            s.send(payload[i:i + 1])
            i += 1
            got = s.recv(4096)
            if got == b"":
                out["closed_after"] = time.monotonic() - t0
                return
            out.setdefault("answer", got[:120])
        except socket.timeout:
            continue
        except (BrokenPipeError, ConnectionResetError, OSError):
            out["closed_after"] = time.monotonic() - t0
            return
    out["still_open_after"] = time.monotonic() - t0
    s.close()


@case(SLOW_END)
def test_slow_clients_are_cut_off(d):
    if "slow" not in CTX:
        raise Skip("the slow clients did not start")
    dm = CTX["slow_daemon"]
    for t, _ in CTX["slow"]:
        t.join(SLOW_CLIENT_BUDGET_S + 5)
    try:
        msgs = []
        for _, out in CTX["slow"]:
            if "closed_after" not in out:
                state = (f"still connected after {out['still_open_after']:.0f}s"
                         if "still_open_after" in out else f"not measured: {out}")
                msgs.append(f"a client sending its {out['what']} one byte per second was "
                            f"{state}")
            elif out["closed_after"] > SLOW_CLIENT_CUT_S:
                msgs.append(f"a client sending its {out['what']} one byte per second was cut "
                            f"off only after {out['closed_after']:.0f}s")
            elif out.get("answer") and not out["answer"].startswith(b"HTTP/1.1 4") and \
                    not out["answer"].startswith(b"HTTP/1.1 5"):
                msgs.append(f"slow {out['what']}: answered {out['answer']!r}")
        expect(dm.client.health().status == 200, "health after the slow clients")
        expect(not msgs, "; ".join(msgs) + f" (want <= {SLOW_CLIENT_CUT_S}s: http.md's "
               "watchdog cuts a connection 10 s (headers) or 20 s (a slow body) after it began waiting)")
    finally:
        stop_clean(dm, "slowloris daemon")


def _probe_health(port, source="127.0.0.1", timeout=3):
    """One GET /v1/health on a new connection from source: the status, or the error."""
    try:
        s = socket.create_connection(("127.0.0.1", port), timeout=timeout, source_address=(source, 0))
        s.sendall(b"GET /v1/health HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n")
        r = read_response(s, timeout=timeout)
        s.close()
        return r.status if r else "closed"
    except OSError as e:
        return repr(e)


def _open_idle(port, n, source="127.0.0.1"):
    socks = []
    for _ in range(n):
        try:
            socks.append(socket.create_connection(("127.0.0.1", port), timeout=2,
                                                  source_address=(source, 0)))
        except OSError:
            break
    return socks


@case(SLOW_END)
def test_idle_connections_do_not_take_every_slot(d):
    # issue 18, item 6: 2,000 idle connections took the 1,000 slots and /v1/health stopped
    # answering for ~20 s; once the slots are crowded the connections waiting longest for
    # their headers are cut, so probes are served
    import resource
    soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
    if hard < 2600:
        raise Skip(f"needs 2,600 file descriptors (the hard limit is {hard})")
    resource.setrlimit(resource.RLIMIT_NOFILE, (max(soft, 2600), hard))
    dm = spawn("crowd", ["--max-client-connections", "0"])
    socks = _open_idle(dm.port, 1500)
    try:
        time.sleep(1)
        answers = []
        for _ in range(16):
            answers.append(_probe_health(dm.port))
            time.sleep(0.1)
        good = answers.count(200)
        expect(good >= 15, f"/v1/health beside 1,500 idle connections: {good} of 16 answered ({answers[:6]})")
    finally:
        for s in socks:
            s.close()
    stop_clean(dm, "crowded daemon")


@case(SLOW_END)
def test_one_client_address_cannot_hold_every_connection(d):
    dm = spawn("per-client", ["--max-client-connections", "20"])
    socks = _open_idle(dm.port, 60)
    try:
        time.sleep(0.5)
        cut = 0
        for s in socks:
            s.settimeout(0.2)
            try:
                cut += s.recv(1) == b""
            except socket.timeout:
                pass
            except OSError:
                cut += 1
        expect(cut >= 40, f"of 60 connections from one address with --max-client-connections 20, "
               f"{cut} were refused")
        expect(_probe_health(dm.port, source="127.0.0.2") == 200, "a probe from another address")
    finally:
        for s in socks:
            s.close()
    stop_clean(dm, "daemon with --max-client-connections 20")


# the slow clients run through every other group: move their groups to both ends
GROUPS.remove(SLOW_START)
GROUPS.insert(0, SLOW_START)
GROUPS.remove(SLOW_END)
GROUPS.append(SLOW_END)


# ================================================================================

def run_group(g, results):
    tests = [t for t in g.tests if not FILTERS or any(f in f"{g.name}/{t.__name__}"
                                                      for f in FILTERS)]
    if not tests:
        return
    if g.setup:
        g.setup(g)
    d = None
    if not g.own:
        d = Daemon(MESHD, g.name, g.args, env=g.env, token=g.token)
        DAEMONS.append(d)
        try:
            d.start()
        except Failure as e:
            for t in tests:
                report(results, f"{g.name}/{t.__name__}", "fail", f"daemon did not start: {e}")
            d.kill()
            return
    for t in tests:
        name = f"{g.name}/{t.__name__}"
        SCHEMA.current_test = name
        t0 = time.monotonic()
        status, msg = "pass", ""
        try:
            t(d)
        except Skip as e:
            status, msg = "skip", str(e)
        except Failure as e:
            status, msg = "fail", str(e)
        except Exception as e:
            status, msg = "fail", f"{type(e).__name__}: {e}\n{traceback.format_exc(limit=4)}"
        SCHEMA.take_errors()  # reported per route at the end (schema/...)
        if d is not None:
            ok, why = True, ""
            if not d.alive():
                ok, why = False, f"the daemon died (exit {d.proc.returncode})"
            else:
                try:
                    r = d.client.health(timeout=5)
                    if r.status != 200:
                        ok, why = False, f"/v1/health answered {r.brief()}"
                except OSError as e:
                    ok, why = False, f"/v1/health did not answer: {e!r}"
            if not ok:
                status = "fail"
                msg = (msg + "\n        " if msg else "") + f"after this test {why}; " + \
                    d.stderr_tail(1500)
                stopped = d.stop(timeout=10)
                msg += "".join(f"\n        {p}" for p in stopped[:-1])
                d.restarts += 1
                try:
                    d.start()
                except Failure as e:
                    report(results, name, status, msg, time.monotonic() - t0)
                    for rest in tests[tests.index(t) + 1:]:
                        report(results, f"{g.name}/{rest.__name__}", "fail",
                               f"daemon did not restart: {e}")
                    return
        report(results, name, status, msg, time.monotonic() - t0)
    if d is not None:
        t0 = time.monotonic()
        problems = d.stop()
        report(results, f"{g.name}/sigterm_exits_0_without_sanitizer_reports",
               "fail" if problems else "pass", "; ".join(problems), time.monotonic() - t0)


def report_schema(results):
    """One test per (method, route, status) whose responses did not match openapi.yaml."""
    if SCHEMA.spec is None:
        report(results, "schema/responses_match_openapi", "skip", SCHEMA.why_off)
        return
    if not SCHEMA.by_route:
        report(results, "schema/responses_match_openapi", "pass")
        return
    for (method, template, status), errs in sorted(SCHEMA.by_route.items(),
                                                   key=lambda kv: (kv[0][1], kv[0][0], kv[0][2])):
        lines = [f"{e} [{n}x, e.g. {path} in {test}]" for e, (n, path, test) in errs.items()]
        report(results, f"schema/{method} {template} -> {status}", "fail",
               "\n        ".join(lines[:6]) + (f"\n        (+{len(lines) - 6} more)"
                                               if len(lines) > 6 else ""))


def report(results, name, status, msg="", secs=0.0):
    results.append((name, status, msg))
    tag = {"pass": "ok  ", "fail": "FAIL", "skip": "skip"}[status]
    line = f"  {tag} {name} ({secs:.1f}s)"
    if msg and status != "pass":
        line += f": {msg}"
    print(line, flush=True)


def main():
    if not os.access(MESHD, os.X_OK):
        print(f"api: {MESHD} is not an executable")
        print("api: 0 passed, 1 failed, 0 skipped")
        return 1
    print(f"api: {MESHD}; tmp {TMP}")
    print("api: schema check " + (f"on ({SCHEMA.module.__file__})" if SCHEMA.spec
                                  else f"off: {SCHEMA.why_off}"))
    results = []
    t0 = time.monotonic()
    for g in GROUPS:
        print(f"== {g.name}", flush=True)
        run_group(g, results)
    report_schema(results)
    passed = sum(1 for _, s, _ in results if s == "pass")
    failed = sum(1 for _, s, _ in results if s == "fail")
    skipped = sum(1 for _, s, _ in results if s == "skip")
    if SCHEMA.spec is not None:
        print(f"api: {SCHEMA.checked} JSON responses checked against proto/openapi.yaml")
    print(f"api: {time.monotonic() - t0:.0f}s")
    print(f"api: {passed} passed, {failed} failed, {skipped} skipped")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
