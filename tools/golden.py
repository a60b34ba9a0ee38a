#!/usr/bin/env python3
"""Record or check `meshd process` outputs of every operation and method on every mesh.

    tools/golden.py record DIR   # run every case, keep each JSON result (stats without times)
    tools/golden.py check DIR    # run again, report every case whose output differs

For refactors that must not change results: record before, check after. Runs with
MESHD (default build/meshd) and the meshes of ../shared/meshes, two cases at a time.
A case that fails records its exit code and message, so a refusal must stay a refusal.
"""
import concurrent.futures
import hashlib
import json
import os
import subprocess
import sys
import tempfile

import optable

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
MESHES = os.path.join(ROOT, "..", "shared", "meshes")
MESHD = os.environ.get("MESHD", os.path.join(ROOT, "build", "meshd"))

# every method of every operation, plus the variants that take other code paths
EXTRA = {
    "curvature": [["method=cotan", "weights=robust"]],
    "smooth": [["method=laplacian", "weights=uniform"], ["method=taubin", "weights=uniform"],
               ["method=implicit", "weights=uniform"], ["method=lmo", "weights=uniform"],
               ["method=lmo", "lmo_mode=shape"], ["method=lmo", "position_weighting=curvature"]],
    "parameterize": [["method=lscm", "pinning=free"], ["method=tutte", "boundary=square"]],
    "remesh": [["curvature_weight=2", "target_vertices=2000"]],
}


def cases():
    meshes = sorted(f for f in os.listdir(MESHES) if f.endswith((".obj", ".ply", ".drc")))
    variants = {}
    for name, _, params in optable.operations(MESHD):
        variants.setdefault(name, []).append(params)
    for name, vs in variants.items():
        needed = [p for p in vs[0] if not p.startswith("method=")]
        vs += [needed + extra for extra in EXTRA.get(name, [])]
        for mesh in meshes:
            for v in vs:
                yield name, mesh, v


def strip_times(obj):
    if isinstance(obj, dict):
        return {k: strip_times(v) for k, v in obj.items() if not k.startswith("time_")}
    if isinstance(obj, list):
        return [strip_times(v) for v in obj]
    return obj


def run_case(case):
    op, mesh, params = case
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "out.json")
        cmd = [MESHD, "process", op, os.path.join(MESHES, mesh), out]
        for p in params:
            cmd += ["--param", p]
        r = subprocess.run(cmd, capture_output=True, text=True)
        if r.returncode != 0:
            return {"exit": r.returncode, "error": r.stderr.strip()}
        with open(out) as f:
            return strip_times(json.load(f))


def deviation(old, new, path="", worst=None):
    """The largest relative difference between two results of the same shape, as
    (relative difference, where); (inf, where) when the shapes, strings or integers differ."""
    worst = worst or [0.0, ""]
    if isinstance(old, dict) and isinstance(new, dict):
        if old.keys() != new.keys():
            return [float("inf"), path + " keys"]
        for k in old:
            deviation(old[k], new[k], path + "." + k, worst)
    elif isinstance(old, list) and isinstance(new, list):
        if len(old) != len(new):
            return [float("inf"), path + " length"]
        if old and all(isinstance(x, (int, float)) for x in old + new):
            # a field or a coordinate array: differences relative to the array's scale
            scale = max(max(abs(x) for x in old), 1e-300)
            i, d = max(enumerate(abs(a - b) / scale for a, b in zip(old, new)), key=lambda t: t[1])
            if d > worst[0]:
                worst[:] = [d, "%s[%d] (relative to the array's largest value)" % (path, i)]
            return worst
        for i, (a, b) in enumerate(zip(old, new)):
            deviation(a, b, "%s[%d]" % (path, i), worst)
    elif isinstance(old, float) or isinstance(new, float):
        if not isinstance(old, (int, float)) or not isinstance(new, (int, float)):
            worst[:] = [float("inf"), path]
        else:
            d = abs(old - new) / max(abs(old), abs(new), 1e-300) if old != new else 0.0
            if d > worst[0]:
                worst[:] = [d, path]
    elif old != new:
        worst[:] = [float("inf"), path]
    return worst


def name(case):
    op, mesh, params = case
    return "-".join([op, mesh] + [p.replace("=", "_") for p in params]) + ".json"


def main():
    if len(sys.argv) != 3 or sys.argv[1] not in ("record", "check"):
        sys.exit(__doc__)
    mode, folder = sys.argv[1], sys.argv[2]
    if not os.path.isdir(MESHES):
        sys.exit("golden: no ../shared/meshes here")
    os.makedirs(folder, exist_ok=True)
    all_cases = list(cases())
    differ = 0
    with concurrent.futures.ThreadPoolExecutor(2) as pool:
        for case, result in zip(all_cases, pool.map(run_case, all_cases)):
            path = os.path.join(folder, name(case))
            text = json.dumps(result, sort_keys=True)
            if mode == "record":
                with open(path, "w") as f:
                    f.write(text)
                status = "exit %d" % result["exit"] if "exit" in result else "ok"
                print("recorded", name(case), status, flush=True)
                continue
            try:
                with open(path) as f:
                    old = f.read()
            except FileNotFoundError:
                print("NEW     ", name(case), flush=True)
                continue
            if old != text:
                differ += 1
                with open(path + ".new", "w") as f:
                    f.write(text)
                d, where = deviation(json.loads(old), result)
                print("DIFFERS  %s  max relative difference %.3g at %s" % (name(case), d, where),
                      flush=True)
    if mode == "check":
        print("%d of %d cases differ" % (differ, len(all_cases)))
        sys.exit(1 if differ else 0)


if __name__ == "__main__":
    main()
