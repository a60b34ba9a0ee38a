#!/usr/bin/env python3
"""CLI tests: run build/meshd on files and check outputs, stats and exit codes.

Usage: test_cli.py PATH/TO/meshd. Tests that need ../shared/meshes skip when it is absent.
Prints one closing line "cli: N passed, N failed, N skipped".
"""
import json
import os
import struct
import subprocess
import sys
import tempfile
import traceback

MESHD = os.path.abspath(sys.argv[1] if len(sys.argv) > 1 else "build/meshd")
SHARED = os.environ.get("MESHD_SHARED_MESHES", os.path.join(os.getcwd(), "..", "shared", "meshes"))
TMP = tempfile.mkdtemp(prefix="meshd-cli-")

# the closed octahedron of tests/data (6 vertices, 8 faces)
with open(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "data", "octahedron.obj"),
          encoding="ascii") as _f:
    OCTAHEDRON = _f.read()


class Skip(Exception):
    pass


def run(*args, stdin=None):
    p = subprocess.run([MESHD, *args], input=stdin, capture_output=True, timeout=120)
    return p.returncode, p.stdout.decode(errors="replace"), p.stderr.decode(errors="replace")


def write(name, text):
    path = os.path.join(TMP, name)
    with open(path, "wb") as f:
        f.write(text.encode() if isinstance(text, str) else text)
    return path


def shared(name):
    path = os.path.join(SHARED, name)
    if not os.path.exists(path):
        raise Skip(f"{path} not found (../shared/meshes is absent)")
    return path


def expect(cond, what):
    if not cond:
        raise AssertionError(what)


# ---- tests ----

def test_version_prints_name_and_version():
    rc, out, _ = run("version")
    expect(rc == 0 and out.startswith("meshd "), f"version: rc {rc}, {out!r}")


def test_every_command_takes_help():
    # issue 19: `meshd serve --help` and `meshd process --help` were "unknown flag"
    rc, out, err = run("serve", "--help")
    expect(rc == 0 and "--max-stored-mb" in out and "MESHD_LISTEN" in out, f"serve --help: {rc} {out[:200]!r} {err!r}")
    rc, out, _ = run("process", "--help")
    expect(rc == 0 and "--param [STEP.]NAME=VALUE" in out and "geodesic" in out, f"process --help: {rc} {out[:200]!r}")
    rc, out, _ = run("process", "geodesic", "--help")
    expect(rc == 0 and out.startswith("geodesic") and "time_factor" in out, f"process geodesic --help: {out[:200]!r}")
    rc, out, _ = run("process", "curvature", "in.obj", "out.obj", "-h")
    expect(rc == 0 and "fit_rings" in out, f"-h after the arguments: {rc} {out[:100]!r}")
    for cmd in ("info", "ops", "version"):
        rc, out, _ = run(cmd, "--help")
        expect(rc == 0 and f"meshd {cmd}" in out, f"{cmd} --help: {rc} {out!r}")


def test_docs_parameters_md_is_generated_from_the_table():
    # docs/parameters.md lists every parameter of every operation: it must be what the
    # table says now (make docs regenerates it)
    here = os.path.dirname(os.path.abspath(__file__))
    root = os.path.dirname(os.path.dirname(here))
    gen = subprocess.run([sys.executable, os.path.join(root, "tools", "gen_params_doc.py"), MESHD],
                         capture_output=True, text=True, check=True).stdout
    with open(os.path.join(root, "docs", "parameters.md"), encoding="utf-8") as f:
        expect(f.read() == gen, "docs/parameters.md differs from the operation table: run make docs")


def test_a_pipeline_on_the_command_line():
    # issue 19: OP1,OP2,... runs each step on the previous one's output; STEP.NAME or a
    # step's index picks a step's parameter, a plain NAME goes to every step that has it
    src = write("pipe-in.obj", open(os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                                                 "data", "octahedron.obj")).read())
    out = os.path.join(TMP, "pipe.json")
    stats = os.path.join(TMP, "pipe-stats.json")
    rc, _, err = run("process", "curvature,geodesic", src, out, "--param", "method=cotan",
                     "--param", "2.sources=0", "--stats", stats)
    expect(rc == 0, f"pipeline: rc {rc} {err}")
    with open(out) as f:
        mesh = json.load(f)
    expect("mean_curvature" in mesh["fields"] and "distance" in mesh["fields"], list(mesh["fields"]))
    with open(stats) as f:
        st = json.load(f)
    expect([s["operation"] for s in st["steps"]] == ["curvature", "geodesic"] and st["steps"][0]["method"] == "cotan", st)
    rc, _, err = run("process", "curvature,geodesic", src, out, "--param", "geodesic.sources=99")
    expect(rc == 2 and "step 2 of 2 (geodesic)" in err, f"a step refusing its parameter: rc {rc} {err!r}")
    rc, _, err = run("process", "curvature,geodesic", src, out, "--param", "nosuch=1")
    expect(rc == 2 and "no step of the pipeline has it" in err, f"unknown parameter: rc {rc} {err!r}")
    rc, _, err = run("process", "curvature,melt", src, out)
    expect(rc == 2 and "no operation 'melt'" in err, f"unknown step: rc {rc} {err!r}")


def test_ops_lists_curvature_with_its_parameters():
    rc, out, _ = run("ops")
    expect(rc == 0 and "curvature" in out and "fit_rings" in out, out)
    rc, out, _ = run("ops", "--json")
    table = json.loads(out)
    ops = {op["name"]: op for op in table["operations"]}
    expect("curvature" in ops, "curvature missing")
    params = {p["name"]: p for p in ops["curvature"]["params"]}
    expect(params["method"]["enum"] == ["cotan", "fit"], params["method"])
    expect(params["fit_rings"]["minimum"] == 1 and params["fit_rings"]["maximum"] == 4, params)
    fields = {f["name"]: f["dims"] for f in ops["curvature"]["fields"]}
    expect(fields["normal"] == 3 and fields["mean_curvature"] == 1, fields)


def test_process_json_output_has_every_field_and_stats():
    src = write("octa.obj", OCTAHEDRON)
    dst = os.path.join(TMP, "octa.json")
    rc, out, err = run("process", "curvature", src, dst, "--param", "method=cotan")
    expect(rc == 0, f"rc {rc}: {err}")
    stats = json.loads(out)
    expect(stats["operation"] == "curvature" and stats["method"] == "cotan", stats)
    expect("time_total_s" in stats and "conventions" in stats, stats)
    expect(abs(stats["gauss_bonnet_sum"] - 4 * 3.141592653589793) < 1e-12, stats)
    mesh = json.load(open(dst))
    expect(mesh["vertex_count"] == 6 and mesh["face_count"] == 8, mesh.keys())
    expect(len(mesh["vertices"]) == 18 and len(mesh["faces"]) == 24, "flat arrays")
    for name in ["normal", "vertex_area", "mean_curvature", "gaussian_curvature", "k_min",
                 "k_max", "dir_min", "dir_max", "is_boundary"]:
        f = mesh["fields"][name]
        expect(len(f["data"]) == f["dims"] * 6, name)
        expect(all(x is not None for x in f["data"]), f"{name} has null (NaN)")
    # an octahedron's vertex: angle defect 2pi - 4 * pi/3 over a third of its 4 faces' area
    k = mesh["fields"]["gaussian_curvature"]["data"][0]
    expect(k > 0, k)


def test_process_ply_has_all_fields_as_properties():
    src = write("octa.obj", OCTAHEDRON)
    dst = os.path.join(TMP, "octa.ply")
    rc, _, err = run("process", "curvature", src, dst)
    expect(rc == 0, err)
    data = open(dst, "rb").read()
    header = data[: data.index(b"end_header\n")].decode()
    expect("format binary_little_endian 1.0" in header, header)
    for prop in ["x", "y", "z", "nx", "ny", "nz", "mean_curvature", "dir_min_0", "is_boundary"]:
        expect(f" {prop}\n" in header, f"property {prop} missing in\n{header}")


def test_process_obj_output_reads_back():
    src = write("octa.obj", OCTAHEDRON)
    dst = os.path.join(TMP, "octa-out.obj")
    rc, _, err = run("process", "curvature", src, dst)
    expect(rc == 0, err)
    rc, out, err = run("info", dst)
    facts = json.loads(out)
    expect(rc == 0 and facts["vertices"] == 6 and facts["faces"] == 8, out + err)


def test_ply_output_reads_back_as_input_with_its_fields():
    src = write("octa.obj", OCTAHEDRON)
    ply = os.path.join(TMP, "octa-fields.ply")
    rc, _, err = run("process", "curvature", src, ply, "--param", "method=cotan")
    expect(rc == 0, err)
    rc, out, err = run("info", ply)
    facts = json.loads(out)
    expect(rc == 0 and facts["vertices"] == 6 and facts["faces"] == 8, out + err)
    # the fields come back by name; running again on the PLY gives the same curvature
    dst = os.path.join(TMP, "octa-again.json")
    rc, _, err = run("process", "curvature", ply, dst, "--param", "method=cotan")
    expect(rc == 0, err)
    mesh = json.load(open(dst))
    expect("dir_min" in mesh["fields"] and mesh["fields"]["dir_min"]["dims"] == 3, mesh["fields"].keys())
    k = mesh["fields"]["gaussian_curvature"]["data"][0]
    expect(abs(k - (2 * 3.141592653589793 - 4 * 3.141592653589793 / 3) / (4 * (3 ** 0.5 / 2) / 3)) < 1e-5, k)


SMOOTH_METHODS = ["laplacian", "taubin", "implicit", "lmo"]


def test_smooth_every_method_writes_displacement_and_volume_stats():
    src = write("octa.obj", OCTAHEDRON)
    for method in SMOOTH_METHODS:
        dst = os.path.join(TMP, f"octa-{method}.json")
        rc, out, err = run("process", "smooth", src, dst, "--param", f"method={method}")
        expect(rc == 0, f"{method}: rc {rc}: {err}")
        stats = json.loads(out)
        expect(stats["method"] == method and "volume_before" in stats and "volume_after" in stats, stats)
        mesh = json.load(open(dst))
        d = mesh["fields"]["displacement"]
        expect(d["dims"] == 3 and len(d["data"]) == 18 and all(x is not None for x in d["data"]), d)
    rc, _, err = run("process", "smooth", src, os.path.join(TMP, "x.json"), "--param", "method=taubin",
                     "--param", "mu=-0.2")
    expect(rc == 2 and "mu" in err, f"rc {rc}: {err}")


def test_smooth_runs_on_every_shared_mesh():
    names = sorted(SHARED_FACTS)
    shared(names[0])
    for name in names:
        for method in SMOOTH_METHODS:
            dst = os.path.join(TMP, "smoothed.ply")
            rc, out, err = run("process", "smooth", shared(name), dst, "--param", f"method={method}",
                               "--param", "iterations=1")
            expect(rc == 0, f"{name} {method}: rc {rc}: {err}")
            stats = json.loads(out)
            expect(stats["iterations_run"] == 1, f"{name} {method}: {stats}")
            expect(stats["volume_after"] is not None, f"{name} {method}: non-finite volume")


PARAM_METHODS = ["tutte", "shape_preserving", "mean_value", "harmonic", "lscm"]
DISKS = ["camelhead.obj", "face.obj", "camel_b.obj", "alligator.obj", "woody.obj"]


def test_parameterize_obj_output_carries_uv_as_vt():
    src = shared("woody.obj")
    dst = os.path.join(TMP, "woody-uv.obj")
    rc, out, err = run("process", "parameterize", src, dst)
    expect(rc == 0, f"rc {rc}: {err}")
    stats = json.loads(out)
    expect(stats["method"] == "lscm" and stats["flipped_triangles"] == 0, stats)
    vt = [list(map(float, l.split()[1:3])) for l in open(dst) if l.startswith("vt ")]
    v = [l for l in open(dst) if l.startswith("v ")]
    f = [l for l in open(dst) if l.startswith("f ")]
    expect(len(vt) == len(v) == 694, f"{len(vt)} vt for {len(v)} v")
    expect(all(0 <= x <= 1 for t in vt for x in t), "vt outside [0,1]")
    expect(all("/" in l for l in f), "faces without vt indices")
    # and it reads back with its texture coordinates
    rc, out, err = run("info", dst)
    expect(rc == 0 and json.loads(out)["has_texcoords"], f"rc {rc}: {err} {out}")


def test_parameterize_every_method_on_every_disk_without_flips():
    shared(DISKS[0])
    for name in DISKS:
        for method in PARAM_METHODS:
            dst = os.path.join(TMP, "p.json")
            rc, out, err = run("process", "parameterize", shared(name), dst, "--param", f"method={method}")
            expect(rc == 0, f"{name} {method}: rc {rc}: {err}")
            stats = json.loads(out)
            mesh = json.load(open(dst))
            uv = mesh["fields"]["uv"]
            expect(uv["dims"] == 2 and len(uv["data"]) == 2 * mesh["vertex_count"], f"{name}: uv")
            expect(all(x is not None and 0 <= x <= 1 for x in uv["data"]), f"{name} {method}: uv range")
            for key in ("angle_distortion", "area_distortion", "source_vertex"):
                expect(key in mesh["fields"], f"{name} {method}: no {key}")
            if method != "harmonic":  # harmonic may fold; it is reported, not required
                expect(stats["flipped_triangles"] == 0, f"{name} {method}: {stats['flipped_triangles']} flips")
            for key in ("angle_distortion_mean", "area_distortion_max", "stretch_l2", "stretch_linf",
                        "boundary_length", "time_solver_s"):
                expect(isinstance(stats.get(key), (int, float)), f"{name} {method}: stat {key}")


def test_parameterize_closed_mesh_cut_auto_and_none():
    src = write("octa.obj", OCTAHEDRON)
    dst = os.path.join(TMP, "octa-uv.json")
    rc, out, err = run("process", "parameterize", src, dst)
    expect(rc == 0, f"rc {rc}: {err}")
    stats = json.loads(out)
    mesh = json.load(open(dst))
    expect(mesh["vertex_count"] > 6 and stats["seam_edges"] >= 2, stats)
    src_v = mesh["fields"]["source_vertex"]["data"]
    expect(sorted(set(int(x) for x in src_v)) == list(range(6)), src_v)
    rc, _, err = run("process", "parameterize", src, dst, "--param", "cut=none")
    expect(rc == 4 and "0 boundary loops" in err and "genus 0" in err, f"rc {rc}: {err}")
    rc, _, err = run("process", "parameterize", src, dst, "--param", "pin_a=1")
    expect(rc == 2 and "pin_b" in err, f"rc {rc}: {err}")


def test_stdin_to_stdout_with_format():
    rc, out, err = run("process", "curvature", "-", "-", "--format", "json",
                       stdin=OCTAHEDRON.encode())
    expect(rc == 0, err)
    mesh = json.loads(out)
    expect("mean_curvature" in mesh["fields"], mesh.keys())


def test_bad_parameter_value_exits_2_naming_it():
    src = write("octa.obj", OCTAHEDRON)
    for param, needle in [("method=foo", "cotan, fit"), ("fit_rings=9", "[1, 4]"),
                          ("fit_rings=1.5", "integer"), ("fit_rings=abc", "fit_rings"),
                          ("colour=red", "unknown parameter 'colour'"), ("novalue", "NAME=VALUE")]:
        rc, _, err = run("process", "curvature", src, os.path.join(TMP, "x.json"), "--param", param)
        expect(rc == 2 and needle in err, f"{param}: rc {rc}, {err!r}")


def test_unknown_operation_and_command_exit_2():
    src = write("octa.obj", OCTAHEDRON)
    rc, _, err = run("process", "frobnicate", src, os.path.join(TMP, "x.json"))
    expect(rc == 2 and "frobnicate" in err, err)
    rc, _, err = run("frobnicate")
    expect(rc == 2, err)
    rc, _, err = run("process", "curvature", src, os.path.join(TMP, "x.xyz"))
    expect(rc == 2 and "output format" in err, err)


def test_bad_meshes_exit_3_with_the_line():
    cases = {
        "index.obj": ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n", "line 4"),
        "zero.obj": ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n", "line 4"),
        "nan.obj": ("v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n", "line 2"),
        "empty.obj": ("", "no faces"),
        "garbage.obj": (bytes(range(256)) * 4, "line"),
    }
    for name, (text, needle) in cases.items():
        src = write(name, text)
        rc, _, err = run("process", "curvature", src, os.path.join(TMP, "x.json"))
        expect(rc == 3 and needle in err, f"{name}: rc {rc}, {err!r}")
        rc, _, err = run("info", src)
        expect(rc == 3, f"info {name}: rc {rc}")
    rc, _, err = run("info", os.path.join(TMP, "does-not-exist.obj"))
    expect(rc == 3 and "does-not-exist" in err, err)


def test_info_reports_the_facts_keys():
    src = write("octa.obj", OCTAHEDRON)
    rc, out, _ = run("info", src)
    facts = json.loads(out)
    expect(rc == 0, out)
    want = {"vertices": 6, "faces": 8, "edges": 12, "components": 1, "boundary_loops": 0,
            "nonmanifold_edges": 0, "nonmanifold_vertices": 0, "euler_characteristic": 2,
            "genus": 0, "degenerate_faces": 0, "unreferenced_vertices": 0,
            "polygons_triangulated": 0}
    for k, v in want.items():
        expect(facts[k] == v, f"{k}: {facts[k]} != {v}")
    expect(facts["bbox_min"] == [-1, -1, -1] and facts["bbox_max"] == [1, 1, 1], facts)


# the reference table of ../shared/meshes/README.md
SHARED_FACTS = {
    "stanford-bunny.obj": (34834, 69451, 1, 5, -3),
    "armadillo.obj": (43243, 86482, 1, 0, 2),
    "spot.obj": (2930, 5856, 1, 0, 2),
    "bumpy-cube.obj": (19970, 39936, 1, 0, 2),
    "fandisk.obj": (6475, 12946, 1, 0, 2),
    "fertility.obj": (4494, 9000, 1, 0, -6),
    "camelhead.obj": (11381, 22704, 1, 1, 1),
    "face.obj": (25905, 51712, 1, 1, 1),
    "camel_b.obj": (2032, 3576, 1, 1, 1),
    "alligator.obj": (3208, 5981, 1, 1, 1),
    "woody.obj": (694, 1267, 1, 1, 1),
    "beast.obj": (32311, 64618, 1, 0, 4),
    "suzanne.obj": (507, 968, 3, 4, 3),
}


def test_info_matches_the_shared_meshes_table():
    for name, (v, f, comps, loops, chi) in SHARED_FACTS.items():
        rc, out, err = run("info", shared(name))
        expect(rc == 0, f"{name}: {err}")
        facts = json.loads(out)
        got = (facts["vertices"], facts["faces"], facts["components"], facts["boundary_loops"],
               facts["euler_characteristic"])
        expect(got == (v, f, comps, loops, chi), f"{name}: {got} != {(v, f, comps, loops, chi)}")
    facts = json.loads(run("info", shared("stanford-bunny.obj"))[1])
    expect(facts["unreferenced_vertices"] == 1113 and facts["genus"] == 0, facts)
    facts = json.loads(run("info", shared("fertility.obj"))[1])
    expect(facts["genus"] == 4, facts)
    facts = json.loads(run("info", shared("beast.obj"))[1])
    expect(facts["nonmanifold_edges"] == 2 and facts["genus"] is None, facts)
    expect(facts["polygons_triangulated"] > 0, facts)
    facts = json.loads(run("info", shared("suzanne.obj"))[1])
    expect(facts["nonmanifold_edges"] == 1 and facts["genus"] is None, facts)


def test_bunny_curvature_to_ply_writes_all_fields():
    src = shared("stanford-bunny.obj")
    dst = os.path.join(TMP, "bunny.ply")
    rc, out, err = run("process", "curvature", src, dst)
    expect(rc == 0, err)
    stats = json.loads(out)
    expect(stats["vertices"] == 34834, stats)
    expect(stats["gauss_bonnet_relative_error"] < 1e-9, stats)
    data = open(dst, "rb").read()
    end = data.index(b"end_header\n") + len(b"end_header\n")
    header = data[:end].decode()
    expect("element vertex 34834" in header and "element face 69451" in header, header)
    props = [line.split() for line in header.splitlines() if line.startswith("property ")]
    vprops = [p for p in props if p[1] != "list"]
    expect(len(vprops) == 3 + 15, f"{len(vprops)} vertex properties")  # xyz + 15 field numbers
    size = {"double": 8, "float": 4}
    stride = sum(size[p[1]] for p in vprops)
    body = data[end:end + stride * 34834]
    # every float of every vertex is finite
    fmt = "<" + "".join("d" if p[1] == "double" else "f" for p in vprops)
    for values in struct.iter_unpack(fmt, body):
        if any(x != x or x in (float("inf"), float("-inf")) for x in values):
            raise AssertionError("non-finite value in the PLY")


def test_remesh_closed_mesh_stays_closed_and_hits_the_target():
    """remesh through the CLI: a closed sphere's seam is stitched (closed, chi 2), the count
    is near the target, the stats carry the quality figures, bad targets exit 2."""
    # the octahedron split 1-to-4 three times and projected to the unit sphere (258
    # vertices): the remesher refuses inputs of a few dozen faces (see README)
    verts = [tuple(map(float, l.split()[1:])) for l in OCTAHEDRON.splitlines() if l.startswith("v ")]
    faces = [tuple(int(x) - 1 for x in l.split()[1:]) for l in OCTAHEDRON.splitlines() if l.startswith("f ")]
    for _ in range(3):
        mid, nf = {}, []
        def m(a, b):
            k = (min(a, b), max(a, b))
            if k not in mid:
                p = [(verts[a][i] + verts[b][i]) / 2 for i in range(3)]
                n = sum(x * x for x in p) ** 0.5
                verts.append(tuple(x / n for x in p))
                mid[k] = len(verts) - 1
            return mid[k]
        for a, b, c in faces:
            ab, bc, ca = m(a, b), m(b, c), m(c, a)
            nf += [(a, ab, ca), (ab, b, bc), (ca, bc, c), (ab, bc, ca)]
        faces = nf
    src = write("sphere.obj", "".join(f"v {x} {y} {z}\n" for x, y, z in verts)
                + "".join(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in faces))
    out = os.path.join(TMP, "sphere-remesh.obj")
    rc, so, se = run("process", "remesh", src, out, "--param", "target_vertices=400")
    expect(rc == 0, se)
    stats = json.loads(so)
    expect(abs(stats["vertices"] - 400) <= 20, stats)
    for key in ("min_angle_deg", "triangles_below_30_share", "hausdorff", "time_lloyd_s"):
        expect(key in stats, key)
    rc, so, se = run("info", out)
    facts = json.loads(so)
    expect(facts["boundary_loops"] == 0 and facts["euler_characteristic"] == 2, facts)
    expect(facts["nonmanifold_edges"] == 0 and facts["degenerate_faces"] == 0, facts)
    rc, so, se = run("process", "remesh", src, out, "--param", "target_vertices=3")
    expect(rc == 2 and "target_vertices" in se, (rc, se))
    # the importance map as a PNG of resolution x resolution pixels
    png = os.path.join(TMP, "importance.png")
    rc, so, se = run("process", "remesh", src, out, "--param", "target_vertices=400",
                     "--param", "resolution=128", "--importance-png", png)
    expect(rc == 0, se)
    head = open(png, "rb").read(24)
    expect(head[:8] == b"\x89PNG\r\n\x1a\n" and head[12:16] == b"IHDR", head)
    expect(struct.unpack(">II", head[16:24]) == (128, 128), struct.unpack(">II", head[16:24]))
    rc, so, se = run("process", "curvature", src, out, "--importance-png", png)
    expect(rc == 2 and "importance map" in se, (rc, se))


def main():
    tests = [(n, f) for n, f in sorted(globals().items()) if n.startswith("test_") and callable(f)]
    passed = failed = skipped = 0
    for name, fn in tests:
        try:
            fn()
            print(f"[ OK ] {name}")
            passed += 1
        except Skip as e:
            print(f"[SKIP] {name}: {e}")
            skipped += 1
        except Exception:
            print(f"[FAIL] {name}")
            traceback.print_exc(file=sys.stdout)
            failed += 1
    print(f"cli: {passed} passed, {failed} failed, {skipped} skipped")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
