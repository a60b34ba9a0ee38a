#!/usr/bin/env python3
"""Draco through the CLI and the HTTP API, against programs nobody here wrote.

Usage: test_draco.py PATH/TO/meshd. Needs Debian's `draco` tools (draco_encoder,
draco_decoder; tools/deps.sh installs them); tests that need them or ../shared/meshes skip
when they are absent. Prints one closing line "draco: N passed, N failed, N skipped".

Checks: files made by draco_encoder read with the counts of their OBJ and process; a
format=drc result decodes with draco_decoder and its geometry matches the OBJ result within
the quantization error (every decoded vertex within a step of an OBJ vertex, and the same
faces through that matching); bad files (truncated, corrupted, a point cloud) exit 3 or
answer 400 with a "Draco:" message; the options are checked (exit 2, 400 with param); the
HTTP side: uploads by media type and by sniffing, /v1/process?format=drc, the job's
draco_attributes, ETags that follow the options.
"""
import http.client
import json
import math
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.normpath(os.path.join(HERE, "..", ".."))
MESHD = None
TMP = tempfile.mkdtemp(prefix="meshd-draco-")
SHARED = os.environ.get("MESHD_SHARED_MESHES", os.path.join(ROOT, "..", "shared", "meshes"))
SANITIZER_MARKS = ("ERROR: AddressSanitizer", "LeakSanitizer", "runtime error:")


class Skip(Exception):
    pass


def expect(cond, what):
    if not cond:
        raise AssertionError(what)


def run(*args, stdin=None):
    p = subprocess.run([MESHD, *args], input=stdin, capture_output=True, timeout=300)
    err = p.stderr.decode(errors="replace")
    for mark in SANITIZER_MARKS:
        expect(mark not in err, f"sanitizer report from meshd {' '.join(args)}:\n{err}")
    return p.returncode, p.stdout, err


def tool(name):
    path = shutil.which(name)
    if not path:
        raise Skip(f"{name} not installed (Debian package draco, see tools/deps.sh)")
    return path


def shared(name):
    path = os.path.join(SHARED, name)
    if not os.path.exists(path):
        raise Skip(f"{path} not found (../shared/meshes is absent)")
    return path


def tmp(name):
    return os.path.join(TMP, name)


def write(name, data):
    path = tmp(name)
    with open(path, "wb" if isinstance(data, bytes) else "w") as f:
        f.write(data)
    return path


def read_obj(path):
    """(vertices, faces) of an OBJ (v and f only, 0-based, triangles)."""
    vs, fs = [], []
    with open(path) as f:
        for line in f:
            t = line.split()
            if not t:
                continue
            if t[0] == "v":
                vs.append(tuple(float(x) for x in t[1:4]))
            elif t[0] == "f":
                fs.append(tuple(int(c.split("/")[0]) - 1 for c in t[1:4]))
    return vs, fs


def sphere_obj(n=24):
    """A UV sphere of radius 1.5 (poles joined), as OBJ text."""
    lines = ["v 0 0 1.5"]
    for i in range(1, n):
        th = math.pi * i / n
        for j in range(2 * n):
            ph = 2 * math.pi * j / (2 * n)
            lines.append(f"v {1.5 * math.sin(th) * math.cos(ph):.9f} "
                         f"{1.5 * math.sin(th) * math.sin(ph):.9f} {1.5 * math.cos(th):.9f}")
    lines.append("v 0 0 -1.5")
    ring = lambda i, j: 2 + (i - 1) * 2 * n + j % (2 * n)  # noqa: E731 (1-based)
    last = 2 + (n - 1) * 2 * n
    for j in range(2 * n):
        lines.append(f"f 1 {ring(1, j)} {ring(1, j + 1)}")
        lines.append(f"f {last} {ring(n - 1, j + 1)} {ring(n - 1, j)}")
    for i in range(1, n - 1):
        for j in range(2 * n):
            a, b, c, d = ring(i, j), ring(i, j + 1), ring(i + 1, j), ring(i + 1, j + 1)
            lines.append(f"f {a} {c} {d}")
            lines.append(f"f {a} {d} {b}")
    return "\n".join(lines) + "\n"


def canon(f):
    k = f.index(min(f))
    return f[k:] + f[:k]


def match_geometry(ref, dec, qp):
    """Every vertex of dec is within one quantization step of a vertex of ref, each ref
    vertex is matched, and the faces are the same through the matching."""
    rv, rf = ref
    dv, df = dec
    lo = [min(v[k] for v in rv) for k in range(3)]
    hi = [max(v[k] for v in rv) for k in range(3)]
    step = max(h - l for h, l in zip(hi, lo)) / ((1 << qp) - 1)
    tol = step * 1.01 + 1e-7
    cell = 4 * tol
    grid = {}
    for i, v in enumerate(rv):
        grid.setdefault(tuple(math.floor(x / cell) for x in v), []).append(i)
    to_ref = []
    for v in dv:
        c = tuple(math.floor(x / cell) for x in v)
        best, bd = None, None
        for dx in (-1, 0, 1):
            for dy in (-1, 0, 1):
                for dz in (-1, 0, 1):
                    for i in grid.get((c[0] + dx, c[1] + dy, c[2] + dz), ()):
                        d = max(abs(a - b) for a, b in zip(v, rv[i]))
                        if bd is None or d < bd:
                            best, bd = i, d
        expect(best is not None and bd <= tol, f"decoded vertex {v} has no OBJ vertex within {tol:.3g}")
        to_ref.append(best)
    expect(len(set(to_ref)) == len(rv), f"{len(set(to_ref))} of {len(rv)} OBJ vertices matched")
    expect(len(df) == len(rf), f"{len(df)} faces decoded, {len(rf)} in the OBJ")
    mapped = sorted(canon(tuple(to_ref[i] for i in f)) for f in df)
    expect(mapped == sorted(canon(tuple(f)) for f in rf), "the decoded faces are not the OBJ's")
    return step


# ---------------------------------------------------------------- CLI

def test_draco_encoder_files_read_with_their_obj_counts():
    for name, v, f, loops in [("stanford-bunny.drc", 34834, 69451, 5), ("spot.drc", 2930, 5856, 0),
                              ("face.drc", 25905, 51712, 1)]:
        rc, out, err = run("info", shared(name))
        expect(rc == 0, f"info {name}: {rc} {err}")
        facts = json.loads(out)
        expect((facts["vertices"], facts["faces"], facts["boundary_loops"]) == (v, f, loops),
               f"{name}: {facts}")
    expect(json.loads(run("info", shared("spot.drc"))[1])["has_texcoords"], "spot.drc texcoords")


def test_draco_encoder_output_of_a_new_mesh_processes():
    enc = tool("draco_encoder")
    obj = write("sphere.obj", sphere_obj())
    drc = tmp("sphere_enc.drc")
    p = subprocess.run([enc, "-i", obj, "-o", drc], capture_output=True)
    expect(p.returncode == 0, p.stderr)
    rc, out, err = run("info", drc)
    expect(rc == 0, err)
    facts = json.loads(out)
    ref = json.loads(run("info", obj)[1])
    expect((facts["vertices"], facts["faces"], facts["euler_characteristic"]) ==
           (ref["vertices"], ref["faces"], 2), f"{facts} vs {ref}")
    rc, out, err = run("process", "curvature", drc, tmp("sphere_enc.json"))
    expect(rc == 0, err)
    with open(tmp("sphere_enc.json")) as f:
        mesh = json.load(f)
    h = mesh["fields"]["mean_curvature"]["data"]
    expect(abs(sum(h) / len(h) - 1 / 1.5) < 0.02, f"mean H {sum(h) / len(h)} on a sphere of radius 1.5")


def test_spot_drc_processes_to_every_format():
    src = shared("spot.drc")
    for ext in ("obj", "ply", "json", "drc"):
        rc, out, err = run("process", "curvature", src, tmp(f"spot.{ext}"))
        expect(rc == 0, f"{ext}: {err}")
        expect(json.loads(out)["operation"] == "curvature", out)
    with open(tmp("spot.obj")) as f:
        expect(any(line.startswith("vt ") for line in f), "spot's texcoords reach the OBJ")
    rc, out, err = run("info", tmp("spot.drc"))
    facts = json.loads(out)
    expect(rc == 0 and facts["vertices"] == 2930 and facts["boundary_loops"] == 0 and facts["has_texcoords"],
           f"meshd reads its own .drc back as the mesh it wrote: {facts}")


def check_result_against_draco_decoder(obj_in, name, qp):
    dec = tool("draco_decoder")
    rc, _, err = run("process", "curvature", obj_in, tmp(f"{name}.obj"))
    expect(rc == 0, err)
    rc, _, err = run("process", "curvature", obj_in, tmp(f"{name}.drc"), "--draco-qp", str(qp))
    expect(rc == 0, err)
    p = subprocess.run([dec, "-i", tmp(f"{name}.drc"), "-o", tmp(f"{name}_dec.obj")], capture_output=True)
    expect(p.returncode == 0, p.stdout + p.stderr)
    match_geometry(read_obj(tmp(f"{name}.obj")), read_obj(tmp(f"{name}_dec.obj")), qp)


def test_drc_result_decodes_with_draco_decoder_and_matches_the_obj_result():
    check_result_against_draco_decoder(write("sphere2.obj", sphere_obj(16)), "sphere2", 14)
    check_result_against_draco_decoder(write("sphere3.obj", sphere_obj(16)), "sphere3", 11)


def test_bunny_drc_result_matches_the_obj_result():
    check_result_against_draco_decoder(shared("stanford-bunny.obj"), "bunny", 14)


def test_bad_draco_files_exit_3_saying_what():
    good = write("tet.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n")
    rc, _, err = run("process", "smooth", good, tmp("tet.drc"))
    expect(rc == 0, err)
    with open(tmp("tet.drc"), "rb") as f:
        data = f.read()
    cases = [("truncated.drc", data[: len(data) // 2], "Draco: corrupt or truncated"),
             ("header.drc", data[:8], "truncated header"),
             ("zeros.drc", data[:11] + bytes(64), "Draco: "),
             ("version.drc", b"DRACO\x09\x00" + data[7:], "unsupported bitstream version 9.0")]
    for name, body, msg in cases:
        rc, _, err = run("info", write(name, body))
        expect(rc == 3 and msg in err, f"{name}: exit {rc}: {err}")
        rc, _, err = run("process", "curvature", tmp(name), tmp("x.obj"))
        expect(rc == 3 and msg in err, f"process {name}: exit {rc}: {err}")
    rc, _, err = run("info", "-", "--format", "drc", stdin=data[:20])
    expect(rc == 3 and "Draco" in err, f"stdin: {rc} {err}")


def test_a_point_cloud_exits_3():
    enc = tool("draco_encoder")
    obj = write("pc.obj", sphere_obj(6))
    p = subprocess.run([enc, "-point_cloud", "-i", obj, "-o", tmp("pc.drc")], capture_output=True)
    expect(p.returncode == 0, p.stderr)
    rc, _, err = run("info", tmp("pc.drc"))
    expect(rc == 3 and "point cloud, not a mesh" in err, f"{rc}: {err}")


def test_draco_options_are_checked():
    obj = write("tet2.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n")
    for flag, value, name in [("--draco-qp", "31", "draco_qp"), ("--draco-qp", "x", "draco_qp"),
                              ("--draco-cl", "11", "draco_cl"), ("--draco-vertex-id", "maybe", "draco_vertex_id")]:
        rc, _, err = run("process", "smooth", obj, tmp("o.drc"), flag, value)
        expect(rc == 2 and name in err, f"{flag} {value}: {rc} {err}")
    rc, _, err = run("process", "smooth", obj, tmp("o.drc"), "--draco-speed", "3")
    expect(rc == 2, f"unknown --draco- flag: {rc} {err}")
    sizes = {}
    sphere = write("sizes.obj", sphere_obj(16))
    for qp in ("0", "8", "20"):
        rc, _, err = run("process", "curvature", sphere, tmp(f"q{qp}.drc"), "--draco-qp", qp, "--draco-cl", "10")
        expect(rc == 0, err)
        sizes[qp] = os.path.getsize(tmp(f"q{qp}.drc"))
    expect(sizes["8"] < sizes["20"] and sizes["20"] <= sizes["0"] + 64, f"sizes by qp: {sizes}")
    rc, out, err = run("process", "curvature", obj, "-", "--format", "drc", "--stats", tmp("st.json"))
    expect(rc == 0 and out[:5] == b"DRACO", f"stdout drc: {rc} {err}")


# ---------------------------------------------------------------- HTTP

class Daemon:
    def __init__(self):
        s = socket.socket()
        s.bind(("127.0.0.1", 0))
        self.port = s.getsockname()[1]
        s.close()
        self.log = open(tmp("daemon.log"), "w+")
        self.proc = subprocess.Popen([MESHD, "serve", "--listen", f"127.0.0.1:{self.port}", "--workers", "2"],
                                     stdout=self.log, stderr=subprocess.STDOUT)
        for _ in range(100):
            try:
                if self.request("GET", "/v1/health")[0] == 200:
                    return
            except OSError:
                time.sleep(0.05)
        raise AssertionError("the daemon did not start")

    def request(self, method, path, body=None, ctype=None):
        c = http.client.HTTPConnection("127.0.0.1", self.port, timeout=120)
        headers = {"Content-Type": ctype} if ctype else {}
        c.request(method, path, body=body, headers=headers)
        r = c.getresponse()
        data = r.read()
        c.close()
        return r.status, dict((k.lower(), v) for k, v in r.getheaders()), data

    def stop(self):
        self.proc.send_signal(signal.SIGTERM)
        self.proc.wait(timeout=30)
        self.log.seek(0)
        text = self.log.read()
        for mark in SANITIZER_MARKS:
            expect(mark not in text, f"sanitizer report from the daemon:\n{text}")
        expect(self.proc.returncode == 0, f"daemon exit {self.proc.returncode}")


DAEMON = None


def daemon():
    global DAEMON
    if DAEMON is None:
        DAEMON = Daemon()
    return DAEMON


def problem(status, data, code, param=None, detail=None):
    expect(status == code, f"status {status} (want {code}): {data[:300]}")
    p = json.loads(data)
    if param:
        expect(p.get("param") == param, f"param {p.get('param')} (want {param}): {p}")
    if detail:
        expect(detail in p["detail"], f"detail {p['detail']!r} lacks {detail!r}")
    return p


def test_http_upload_draco_by_media_type_and_by_sniffing():
    d = daemon()
    data = open(shared("spot.drc"), "rb").read()
    for ctype in ("application/x-draco", "application/octet-stream", None):
        st, h, body = d.request("POST", "/v1/meshes", data, ctype)
        expect(st == 201, f"{ctype}: {st} {body[:300]}")
        o = json.loads(body)
        expect(o["format"] == "drc" and o["vertices"] == 2930 and o["faces"] == 5856 and o["has_texcoords"], o)
        expect(o["draco_attributes"] == {"position": 0, "texcoord": 1, "vertex_id": 2}, o["draco_attributes"])
    st, h, body = d.request("GET", f"/v1/meshes/{o['id']}/data")
    expect(st == 200 and h["content-type"] == "application/x-draco" and body[:5] == b"DRACO", f"{st} {h}")
    expect(h["etag"] == f'"{o["id"]}-drc-q14-c7-v1"', h["etag"])
    st, h2, body2 = d.request("GET", f"/v1/meshes/{o['id']}/data?format=drc&draco_qp=10&draco_cl=0&draco_vertex_id=false")
    expect(st == 200 and h2["etag"] == f'"{o["id"]}-drc-q10-c0-v0"', f"{st} {h2}")
    expect(body2 != body, "other options, other bytes")


def test_http_bad_draco_uploads_are_400():
    d = daemon()
    data = open(shared("spot.drc"), "rb").read()
    for body, msg in [(data[:200], "Draco: corrupt or truncated"), (data[:9], "truncated header"),
                      (b"DRACO\x02\x02\x00\x00\x00\x00" + bytes(40), "point cloud")]:
        for path in ("/v1/meshes", "/v1/process?operation=curvature&format=drc"):
            st, _, r = d.request("POST", path, body, "application/x-draco")
            problem(st, r, 400, detail=msg)


def test_http_process_answers_drc_with_its_attribute_ids():
    d = daemon()
    dec = tool("draco_decoder")
    obj = sphere_obj(12).encode()
    st, h, body = d.request("POST", "/v1/process?operation=curvature&format=drc&draco_qp=12", obj, "model/obj")
    expect(st == 200 and h["content-type"] == "application/x-draco" and body[:5] == b"DRACO", f"{st} {body[:200]}")
    st, _, jb = d.request("GET", f"/v1/jobs/{h['x-meshd-job']}")
    res = json.loads(jb)["result"]
    ids = res["draco_attributes"]
    expect(list(ids) == ["position"] + res["fields"] + ["vertex_id"], f"{ids} vs {res['fields']}")
    expect(list(ids.values()) == list(range(len(ids))), ids)
    p = subprocess.run([dec, "-i", write("proc.drc", body), "-o", tmp("proc_dec.obj")], capture_output=True)
    expect(p.returncode == 0, p.stdout + p.stderr)
    st, _, ref = d.request("POST", "/v1/process?operation=curvature&format=obj", obj, "model/obj")
    match_geometry(read_obj(write("proc_ref.obj", ref)), read_obj(tmp("proc_dec.obj")), 12)
    # the result's data, in Draco, also by id
    st, h, again = d.request("GET", f"/v1/meshes/{res['mesh']}/data?format=drc&draco_qp=12")
    expect(st == 200 and again == body, "the same result and options give the same bytes")


def glb_json(body):
    """The JSON chunk of a GLB."""
    expect(body[:4] == b"glTF" and int.from_bytes(body[8:12], "little") == len(body), f"GLB header {body[:12]!r}")
    n = int.from_bytes(body[12:16], "little")
    return json.loads(body[20:20 + n])


def test_http_glb_with_draco_compression():
    # draco_gltf=true: KHR_draco_mesh_compression at draco_qp/draco_cl, its own ETag; the
    # Draco bytes decode (draco_decoder) to the mesh
    d = daemon()
    obj = sphere_obj(12).encode()
    st, h, body = d.request("POST", "/v1/process?operation=curvature&format=glb&draco_gltf=true&draco_qp=12",
                            obj, "model/obj")
    expect(st == 200 and h["content-type"] == "model/gltf-binary", f"{st} {body[:200]}")
    j = glb_json(body)
    expect(j["extensionsRequired"] == ["KHR_draco_mesh_compression"], j.get("extensionsRequired"))
    prim = j["meshes"][0]["primitives"][0]
    ext = prim["extensions"]["KHR_draco_mesh_compression"]
    expect(list(ext["attributes"]) == list(prim["attributes"]), f"{ext} vs {prim['attributes']}")
    view = j["bufferViews"][ext["bufferView"]]
    jlen = int.from_bytes(body[12:16], "little")
    drc = body[20 + jlen + 8 + view["byteOffset"]:][:view["byteLength"]]
    expect(drc[:5] == b"DRACO", drc[:8])
    dec = tool("draco_decoder")
    p = subprocess.run([dec, "-i", write("glb_prim.drc", drc), "-o", tmp("glb_prim.obj")], capture_output=True)
    expect(p.returncode == 0, p.stdout + p.stderr)
    st, _, ref = d.request("POST", "/v1/process?operation=curvature&format=obj", obj, "model/obj")
    match_geometry(read_obj(write("glb_ref.obj", ref)), read_obj(tmp("glb_prim.obj")), 12)
    plain = glb_json(d.request("POST", "/v1/process?operation=curvature&format=glb", obj, "model/obj")[2])
    expect(len(body) < plain["buffers"][0]["byteLength"] / 2,
           f"{len(body)} bytes against {plain['buffers'][0]['byteLength']} uncompressed")
    mid = json.loads(d.request("GET", f"/v1/jobs/{h['x-meshd-job']}")[2])["result"]["mesh"]
    st, h2, again = d.request("GET", f"/v1/meshes/{mid}/data?format=glb&draco_gltf=true&draco_qp=12")
    expect(st == 200 and again == body, "the same result and options give the same bytes")
    expect(h2["etag"] == f'"{mid}-glb-draco-q12-c7"', h2["etag"])
    st, h3, _ = d.request("GET", f"/v1/meshes/{mid}/data?format=gltf&draco_gltf=1")
    expect(st == 200 and h3["etag"] == f'"{mid}-gltf-draco-q14-c7"', f"{st} {h3.get('etag')}")
    st, _, r = d.request("GET", f"/v1/meshes/{mid}/data?format=glb&draco_gltf=maybe")
    problem(st, r, 400, param="draco_gltf")


def test_http_a_field_draco_cannot_hold_is_422():
    # a PLY vertex field of 300 components (wide_0 .. wide_299): Draco attributes hold 127;
    # the other formats still carry it
    n = 300
    head = ["ply", "format ascii 1.0", "element vertex 3", "property float x", "property float y",
            "property float z"] + [f"property float wide_{k}" for k in range(n)] + [
            "element face 1", "property list uchar int vertex_indices", "end_header"]
    rows = [f"{x} {y} 0 " + " ".join(["1"] * n) for x, y in [(0, 0), (1, 0), (0, 1)]]
    ply = "\n".join(head + rows + ["3 0 1 2", ""]).encode()
    d = daemon()
    st, _, r = d.request("POST", "/v1/meshes", ply, "application/x-ply")
    expect(st == 201, f"{st} {r[:200]}")
    mid = json.loads(r)["id"]
    for q in ("format=drc", "format=glb&draco_gltf=true"):
        st, _, r = d.request("GET", f"/v1/meshes/{mid}/data?{q}")
        if q == "format=drc":
            problem(st, r, 422, detail="field wide has 300 components, over the 127")
        else:  # glTF: one attribute per component, 300 of them: the sequential coder
            expect(st == 200, f"{q}: {st} {r[:200]}")
    st, _, r = d.request("GET", f"/v1/meshes/{mid}/data?format=ply")
    expect(st == 200 and b"wide_299" in r[:20000], f"ply: {st}")


def test_http_draco_options_are_checked():
    d = daemon()
    obj = sphere_obj(4).encode()
    for q, param in [("draco_qp=99", "draco_qp"), ("draco_cl=-1", "draco_cl"), ("draco_qp=x", "draco_qp"),
                     ("draco_vertex_id=maybe", "draco_vertex_id"), ("draco_speed=3", "draco_speed"),
                     ("draco_qp=3&draco_qp=4", "draco_qp")]:
        st, _, r = d.request("POST", f"/v1/process?operation=curvature&format=drc&{q}", obj, "model/obj")
        problem(st, r, 400, param=param)
    st, _, r = d.request("POST", "/v1/meshes", obj, "model/obj")
    mid = json.loads(r)["id"]
    st, _, r = d.request("GET", f"/v1/meshes/{mid}/data?format=drc&draco_cl=12")
    problem(st, r, 400, param="draco_cl")


def main():
    global MESHD
    if len(sys.argv) < 2:
        print("usage: test_draco.py PATH/TO/meshd", file=sys.stderr)
        return 2
    MESHD = os.path.abspath(sys.argv[1])
    passed = failed = skipped = 0
    tests = [(n, f) for n, f in globals().items() if n.startswith("test_") and callable(f)]
    for name, fn in tests:
        try:
            fn()
            passed += 1
            print(f"ok   {name}")
        except Skip as e:
            skipped += 1
            print(f"skip {name}: {e}")
        except Exception as e:  # noqa: BLE001 (report and go on)
            failed += 1
            print(f"FAIL {name}: {type(e).__name__}: {e}")
    if DAEMON is not None:
        try:
            DAEMON.stop()
        except Exception as e:  # noqa: BLE001
            failed += 1
            print(f"FAIL daemon shutdown: {e}")
    shutil.rmtree(TMP, ignore_errors=True)
    print(f"draco: {passed} passed, {failed} failed, {skipped} skipped")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
