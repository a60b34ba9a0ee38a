#!/usr/bin/env python3
"""Throw random and broken meshes at every operation and method; report any run that
crashes, hangs, answers an internal error (exit 5) or prints a sanitizer report.

    tools/stress_random.py MESHD [COUNT] [SEED]

Kinds: random triangle soups over few vertices (every edge non-manifold), grids with faces
turned, doubled, dropped and vertices merged or moved onto others, and tiny meshes of one
to five faces. Exit codes 0 (done), 2 (bad parameter), 3 (bad input) and 4 (refused:
topology) are answers; anything else is reported with the mesh kept in the temp folder.
"""
import json
import os
import random
import subprocess
import sys
import tempfile

import optable

MESHD = sys.argv[1]
COUNT = int(sys.argv[2]) if len(sys.argv) > 2 else 30
rng = random.Random(int(sys.argv[3]) if len(sys.argv) > 3 else 1)
TMP = tempfile.mkdtemp(prefix="meshd-stress-")


def soup():
    n = rng.randint(3, 12)
    v = [[rng.uniform(-1, 1) for _ in range(3)] for _ in range(n)]
    f = [tuple(rng.sample(range(n), 3)) for _ in range(rng.randint(1, 30))]
    return v, f


def broken_grid():
    k = rng.randint(2, 12)
    v = [[i / k, j / k, 0.1 * rng.random()] for j in range(k + 1) for i in range(k + 1)]
    f = []
    for j in range(k):
        for i in range(k):
            a = j * (k + 1) + i
            f += [(a, a + 1, a + k + 2), (a, a + k + 2, a + k + 1)]
    for _ in range(rng.randint(0, 6)):
        what = rng.random()
        if what < 0.2 and f:
            i = rng.randrange(len(f))
            a, b, c = f[i]
            f[i] = (a, c, b)                     # turned over
        elif what < 0.4 and f:
            f.append(rng.choice(f))              # doubled
        elif what < 0.6 and len(f) > 1:
            f.pop(rng.randrange(len(f)))         # dropped: holes, pinches
        elif what < 0.8:
            a, b = rng.randrange(len(v)), rng.randrange(len(v))
            v[a] = list(v[b])                    # two vertices on one point
        else:
            a, b = rng.randrange(len(v)), rng.randrange(len(v))
            f = [tuple(b if x == a else x for x in t) for t in f]  # merged: may repeat
            f = [t for t in f if len(set(t)) == 3]
    return v, f


def tiny():
    v = [[rng.uniform(-1, 1) for _ in range(3)] for _ in range(6)]
    f = [tuple(rng.sample(range(6), 3)) for _ in range(rng.randint(1, 5))]
    return v, f


def write(path, v, f):
    used = sorted({i for t in f for i in t})
    with open(path, "w") as out:
        for p in v:
            out.write("v %.17g %.17g %.17g\n" % tuple(p))
        for t in f:
            out.write("f %d %d %d\n" % tuple(i + 1 for i in t))
    return used


def main():
    ops = list(optable.operations(MESHD))
    bad = 0
    runs = 0
    for k in range(COUNT):
        make = rng.choice([soup, broken_grid, tiny])
        v, f = make()
        if not f:
            continue
        path = os.path.join(TMP, f"{k}-{make.__name__}.obj")
        write(path, v, f)
        for op, m, params in ops:
            cmd = [MESHD, "process", op, path, os.path.join(TMP, "out.json")]
            for p in params:
                cmd += ["--param", p]
            if op == "remesh":
                cmd += ["--param", "target_vertices=200"]
            runs += 1
            try:
                r = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
            except subprocess.TimeoutExpired:
                bad += 1
                print(f"HANG  {op} {m or ''} on {path}")
                continue
            sanitizer = "runtime error" in r.stderr or "Sanitizer" in r.stderr
            if r.returncode not in (0, 2, 3, 4) or sanitizer:
                bad += 1
                print(f"BAD   {op} {m or ''} on {path}: exit {r.returncode}: {r.stderr.strip()[-400:]}")
    print(f"stress: {runs} runs, {bad} bad (meshes in {TMP})")
    sys.exit(1 if bad else 0)


if __name__ == "__main__":
    main()
