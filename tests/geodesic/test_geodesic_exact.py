#!/usr/bin/env python3
"""meshd's heat-method geodesic distances against exact polyhedral geodesics.

First the exact reference (exact_geodesic.py, window propagation) is checked on its own:
(a) a flat square with jittered vertices gives Euclidean distances; (b) a triangulated
unit cube gives the shortest paths over the cube (every unfolding enumerated); (c) on every
mesh below it is never above Dijkstra along the edges nor below the straight 3D distance;
(d) a polyhedral cone with a saddle apex and an L-shaped plate with a reflex corner give
their closed forms (paths bend at the saddle or the corner); (e) on every mesh below it is
symmetric, obeys the triangle inequality, and does not change when every vertex is made a
pseudo-source. Then `meshd process geodesic` runs from vertex 0 of small meshes (an
icosphere, a torus, a bumpy sphere, a bumpy plate with a boundary, and the bunny and
fandisk of ../shared/meshes simplified to 1,500 faces when that folder exists) and the
mean relative error of its distances against the exact ones (over the vertices at a
positive distance) must stay under the bound measured for that mesh.

Usage: test_geodesic_exact.py [PATH/TO/meshd]  (default: build/meshd of this checkout).
Prints "  ok   ..." / "  FAIL ..." per check with the measured errors and the reference's
time, and one closing line "geodesic-exact: N passed, N failed"; exits 1 on a failure.
About 20 s on two cores.
"""
import atexit
import heapq
import json
import math
import os
import random
import shutil
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import exact_geodesic  # noqa: E402

ROOT = os.path.normpath(os.path.join(HERE, "..", ".."))
MESHD = os.path.abspath(sys.argv[1] if len(sys.argv) > 1 else os.path.join(ROOT, "build", "meshd"))
SHARED = os.path.normpath(os.path.join(ROOT, "..", "shared", "meshes"))
TMP = tempfile.mkdtemp(prefix="meshd-geodesic-")
atexit.register(shutil.rmtree, TMP, ignore_errors=True)

# The bound on the mean relative error of the heat distances per mesh, about 1.5 times
# the figure measured (printed by each check; meshd's defaults: robust Laplacian, t = h^2,
# Neumann boundary), so that a real regression fails and a change of platform does not.
BOUNDS = {
    "icosphere": 0.032,     # measured 2.10 %
    "torus": 0.045,         # 2.97 %
    "bumpy sphere": 0.026,  # 1.74 %
    "bumpy plate": 0.025,   # 1.62 %
    "bunny": 0.050,         # 3.26 %
    "fandisk": 0.080,       # 5.34 %
}

results = {"passed": 0, "failed": 0}


def check(ok, what):
    results["passed" if ok else "failed"] += 1
    print(f"  {'ok  ' if ok else 'FAIL'} {what}", flush=True)
    return ok


# ---- generated meshes: (vertices, faces) with 0-based faces ----

def grid_plate(n, jitter, height=None, seed=1):
    """The unit square in n x n cells, interior vertices jittered by up to `jitter` of a
    cell, each cell split along a random diagonal; z = height(x, y) when given."""
    rnd = random.Random(seed)
    verts = []
    for j in range(n + 1):
        for i in range(n + 1):
            x, y = i / n, j / n
            if 0 < i < n and 0 < j < n:
                x += rnd.uniform(-jitter, jitter) / n
                y += rnd.uniform(-jitter, jitter) / n
            verts.append((x, y, height(x, y) if height else 0.0))
    faces = []
    for j in range(n):
        for i in range(n):
            a = j * (n + 1) + i
            b, c, d = a + 1, a + n + 1, a + n + 2
            faces += [(a, b, d), (a, d, c)] if rnd.random() < 0.5 else [(a, b, c), (b, d, c)]
    return verts, faces


class Welder:
    """Vertices shared by position (rounded), for meshes built face by face."""

    def __init__(self):
        self.verts, self.index = [], {}

    def __call__(self, p):
        key = tuple(round(c, 9) for c in p)
        if key not in self.index:
            self.index[key] = len(self.verts)
            self.verts.append(tuple(float(c) for c in p))
        return self.index[key]


# the unit cube's faces: origin and two in-plane unit axes
CUBE_FACES = [((0, 0, 0), (1, 0, 0), (0, 1, 0)), ((0, 0, 1), (1, 0, 0), (0, 1, 0)),
              ((0, 0, 0), (1, 0, 0), (0, 0, 1)), ((0, 1, 0), (1, 0, 0), (0, 0, 1)),
              ((0, 0, 0), (0, 1, 0), (0, 0, 1)), ((1, 0, 0), (0, 1, 0), (0, 0, 1))]


def cube(n):
    weld, faces = Welder(), []
    for o, u, v in CUBE_FACES:
        def at(i, j):
            return weld(tuple(o[k] + u[k] * i / n + v[k] * j / n for k in range(3)))
        for j in range(n):
            for i in range(n):
                a, b, c, d = at(i, j), at(i + 1, j), at(i, j + 1), at(i + 1, j + 1)
                faces += [(a, b, d), (a, d, c)] if (i + j) % 2 else [(a, b, c), (b, d, c)]
    return weld.verts, faces


def icosphere(freq, radius=None):
    """The icosahedron with each face cut into freq^2 triangles, projected to the unit
    sphere; radius(p) scales each vertex when given (a bumpy sphere)."""
    t = (1 + 5 ** 0.5) / 2
    ico_v = [(-1, t, 0), (1, t, 0), (-1, -t, 0), (1, -t, 0), (0, -1, t), (0, 1, t),
             (0, -1, -t), (0, 1, -t), (t, 0, -1), (t, 0, 1), (-t, 0, -1), (-t, 0, 1)]
    ico_f = [(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4),
             (11, 10, 2), (10, 7, 6), (7, 1, 8), (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8),
             (3, 8, 9), (4, 9, 5), (2, 4, 11), (6, 2, 10), (8, 6, 7), (9, 8, 1)]
    weld, faces = Welder(), []
    for a, b, c in ico_f:
        A, B, C = ico_v[a], ico_v[b], ico_v[c]

        def at(i, j):
            p = [A[k] + (B[k] - A[k]) * i / freq + (C[k] - A[k]) * j / freq for k in range(3)]
            n = math.sqrt(sum(x * x for x in p))
            return weld(tuple(round(x / n, 12) for x in p))
        for j in range(freq):
            for i in range(freq - j):
                faces.append((at(i, j), at(i + 1, j), at(i, j + 1)))
                if i + j + 1 < freq:
                    faces.append((at(i + 1, j), at(i + 1, j + 1), at(i, j + 1)))
    verts = weld.verts
    if radius:
        verts = [tuple(x * radius(p) for x in p) for p in verts]
    return verts, faces


def torus(nu, nv, big=1.0, small=0.4):
    verts = [((big + small * math.cos(2 * math.pi * j / nv)) * math.cos(2 * math.pi * i / nu),
              (big + small * math.cos(2 * math.pi * j / nv)) * math.sin(2 * math.pi * i / nu),
              small * math.sin(2 * math.pi * j / nv)) for i in range(nu) for j in range(nv)]
    faces = []
    for i in range(nu):
        for j in range(nv):
            a, b = i * nv + j, ((i + 1) % nu) * nv + j
            c, d = i * nv + (j + 1) % nv, ((i + 1) % nu) * nv + (j + 1) % nv
            faces += [(a, b, d), (a, d, c)]
    return verts, faces


def saddle_cone(rays, rings, lift):
    """A polyhedral cone: `rays` straight rays from the apex with heights lift*sin(3 phi),
    points at equal distances along them (rings), every face flat in the plane of two
    consecutive rays. Its apex has an angle sum above 2 pi. Returns the mesh and each
    vertex's intrinsic polar coordinates (r, theta) and the total angle."""
    dirs = []
    for j in range(rays):
        phi = 2 * math.pi * j / rays
        d = (math.cos(phi), math.sin(phi), lift * math.sin(3 * phi))
        n = math.sqrt(sum(x * x for x in d))
        dirs.append(tuple(x / n for x in d))
    theta = [0.0]
    for j in range(rays):
        a, b = dirs[j], dirs[(j + 1) % rays]
        theta.append(theta[-1] + math.acos(max(-1.0, min(1.0, sum(x * y for x, y in zip(a, b))))))
    total = theta.pop()
    verts, polar = [(0.0, 0.0, 0.0)], [(0.0, 0.0)]
    for i in range(1, rings + 1):
        for j in range(rays):
            verts.append(tuple(x * i / rings for x in dirs[j]))
            polar.append((i / rings, theta[j]))

    def at(i, j):
        return 0 if i == 0 else 1 + (i - 1) * rays + j % rays
    faces = []
    for j in range(rays):
        faces.append((0, at(1, j), at(1, j + 1)))
        for i in range(1, rings):
            faces += [(at(i, j), at(i + 1, j), at(i + 1, j + 1)),
                      (at(i, j), at(i + 1, j + 1), at(i, j + 1))]
    return verts, faces, polar, total


def l_plate(n, jitter, seed=2):
    """[0,2]^2 without the open square (1,2)^2, n cells per unit, the interior jittered."""
    rnd = random.Random(seed)
    index, verts = {}, []
    m = 2 * n
    for j in range(m + 1):
        for i in range(m + 1):
            if i > n and j > n:
                continue
            x, y = i / n, j / n
            if 0 < i < m and 0 < j < m and not (i >= n and j >= n):  # off the boundary
                x += rnd.uniform(-jitter, jitter) / n
                y += rnd.uniform(-jitter, jitter) / n
            index[(i, j)] = len(verts)
            verts.append((x, y, 0.0))
    faces = []
    for j in range(m):
        for i in range(m):
            if i >= n and j >= n:
                continue
            a, b, c, d = index[(i, j)], index[(i + 1, j)], index[(i, j + 1)], index[(i + 1, j + 1)]
            faces += [(a, b, d), (a, d, c)] if rnd.random() < 0.5 else [(a, b, c), (b, d, c)]
    return verts, faces


# ---- closed forms ----

def cube_distance(p, q):
    """Shortest path over the unit cube's surface between points p and q: the shortest
    straight segment over all unfoldings of simple face sequences that crosses each
    shared edge in turn (a shortest path never enters a face twice)."""
    def faces_of(x):  # a point of the surface is on each face whose plane holds it
        return [f for f in range(6) if abs(_normal_offset(f, x)) < 1e-12]
    best = math.inf
    for f0 in faces_of(p):
        for f1 in faces_of(q):
            best = min(best, _unfold_search(f0, f1, p, q))
    return best


def _normal_offset(f, x):
    o, u, v = CUBE_FACES[f]
    n = (u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0])
    return sum((x[k] - o[k]) * n[k] for k in range(3))


def _corners(f):
    o, u, v = CUBE_FACES[f]
    return [tuple(o[k] + u[k] * a + v[k] * b for k in range(3))
            for a, b in ((0, 0), (1, 0), (1, 1), (0, 1))]


def _shared_edge(f, g):
    cf = {tuple(c) for c in _corners(f)}
    common = [c for c in _corners(g) if tuple(c) in cf]
    return common if len(common) == 2 else None


def _unfold_search(f0, f1, p, q):
    best = math.inf
    o, u, v = CUBE_FACES[f0]

    def local(x):
        d = [x[k] - o[k] for k in range(3)]
        return (sum(d[k] * u[k] for k in range(3)), sum(d[k] * v[k] for k in range(3)))
    # a face's 2D placement: a function from 3D points of that face to the plane
    start = local(p)

    def extend(seq, place, crossings):
        nonlocal best
        f = seq[-1]
        if f == f1:
            end = place(q)
            if _crosses_in_order(start, end, crossings):
                best = min(best, math.dist(start, end))
        for g in range(6):
            if g in seq:
                continue
            edge = _shared_edge(f, g)
            if not edge:
                continue
            e1, e2 = place(edge[0]), place(edge[1])
            center_f = place(tuple(sum(c[k] for c in _corners(f)) / 4 for k in range(3)))
            extend(seq + [g], _placement(g, edge, e1, e2, center_f), crossings + [(e1, e2)])
    extend([f0], local, [])
    return best


def _placement(g, edge, e1, e2, away):
    """The isometry putting face g beside a placed edge (3D edge -> 2D e1, e2), on the side
    of the edge away from the 2D point `away`."""
    E1, E2 = edge
    ax = [E2[k] - E1[k] for k in range(3)]  # a unit vector: the cube's edges are 1 long
    center = [sum(c[k] for c in _corners(g)) / 4 for k in range(3)]
    w = [center[k] - E1[k] for k in range(3)]
    along = sum(w[k] * ax[k] for k in range(3))
    nrm = [w[k] - along * ax[k] for k in range(3)]
    ln = math.sqrt(sum(x * x for x in nrm))
    nrm = [x / ln for x in nrm]
    ex, ey = e2[0] - e1[0], e2[1] - e1[1]
    px, py = -ey, ex
    if (away[0] - e1[0]) * px + (away[1] - e1[1]) * py > 0:
        px, py = -px, -py

    def place(x):
        d = [x[k] - E1[k] for k in range(3)]
        a = sum(d[k] * ax[k] for k in range(3))
        b = sum(d[k] * nrm[k] for k in range(3))
        return (e1[0] + a * ex + b * px, e1[1] + a * ey + b * py)
    return place


def _crosses_in_order(a, b, edges):
    """Whether segment a-b meets each segment of `edges` (end points included), at
    parameters that do not go back."""
    last = -1e-12
    for e1, e2 in edges:
        dx, dy = b[0] - a[0], b[1] - a[1]
        fx, fy = e2[0] - e1[0], e2[1] - e1[1]
        den = dx * fy - dy * fx
        if abs(den) < 1e-15:
            return False
        s = ((e1[0] - a[0]) * fy - (e1[1] - a[1]) * fx) / den   # along a-b
        t = ((e1[0] - a[0]) * dy - (e1[1] - a[1]) * dx) / den   # along the edge
        if not (-1e-12 <= s <= 1 + 1e-12 and -1e-12 <= t <= 1 + 1e-12) or s < last:
            return False
        last = s
    return True


def cone_distance(p, q, total):
    """Geodesic distance on a flat cone of total angle `total` (> 2 pi) between polar
    points (r, theta): straight when they are less than pi apart, else through the apex."""
    (r1, t1), (r2, t2) = p, q
    gap = abs(t1 - t2) % total
    gap = min(gap, total - gap)
    if gap >= math.pi:
        return r1 + r2
    return math.sqrt(max(r1 * r1 + r2 * r2 - 2 * r1 * r2 * math.cos(gap), 0.0))


def l_distance(p, q):
    """Shortest path in [0,2]^2 minus (1,2)^2: straight when the segment misses the open
    square, else around its corner (1, 1). Points are (x, y, ...)."""
    p, q = p[:2], q[:2]
    # clip the segment against the open square (Liang-Barsky)
    t0, t1 = 0.0, 1.0
    d = (q[0] - p[0], q[1] - p[1])
    for k in range(2):
        if abs(d[k]) < 1e-15:
            if not (1 < p[k] < 2):
                return math.dist(p, q)
            continue
        a, b = (1 - p[k]) / d[k], (2 - p[k]) / d[k]
        t0, t1 = max(t0, min(a, b)), min(t1, max(a, b))
    if t1 - t0 <= 1e-12:
        return math.dist(p, q)
    c = (1.0, 1.0)
    return math.dist(p, c) + math.dist(c, q)


def edge_dijkstra(verts, faces, source):
    adj = [[] for _ in verts]
    for f in faces:
        for k in range(3):
            a, b = f[k], f[(k + 1) % 3]
            w = math.dist(verts[a], verts[b])
            adj[a].append((b, w))
            adj[b].append((a, w))
    dist = [math.inf] * len(verts)
    dist[source] = 0.0
    heap = [(0.0, source)]
    while heap:
        d, v = heapq.heappop(heap)
        if d > dist[v]:
            continue
        for w, l in adj[v]:
            if d + l < dist[w]:
                dist[w] = d + l
                heapq.heappush(heap, (d + l, w))
    return dist


# ---- the reference's own checks ----

def worst_relative(got, want, skip=()):
    worst = 0.0
    for i, (g, w) in enumerate(zip(got, want)):
        if i in skip:
            continue
        worst = max(worst, abs(g - w) / w if w > 0 else abs(g))
    return worst


def check_bounds(name, verts, faces, source, exact):
    """(c): never above Dijkstra along the edges, never below the straight 3D distance."""
    dijkstra = edge_dijkstra(verts, faces, source)
    above = max((e - d) / d for e, d in zip(exact, dijkstra) if d > 0 and d < math.inf)
    below = max((math.dist(verts[source], p) - e) / e
                for e, p in zip(exact, verts) if 0 < e < math.inf)
    reach = all((e < math.inf) == (d < math.inf) for e, d in zip(exact, dijkstra))
    return check(above <= 1e-12 and below <= 1e-12 and reach,
                 f"reference on {name}: <= edge Dijkstra (worst {above:+.1e}), >= 3D distance "
                 f"(worst {below:+.1e}), same vertices reached")


def timed(verts, faces, source):
    t = time.perf_counter()
    d = exact_geodesic.distances(verts, faces, source)
    return d, time.perf_counter() - t


def reference_checks():
    # (a) a convex planar domain: the geodesic is the straight segment
    verts, faces = grid_plate(16, 0.3)
    for source in (0, 8 * 17 + 8):
        d, secs = timed(verts, faces, source)
        err = worst_relative(d, [math.dist(verts[source], p) for p in verts], skip={source})
        check(err <= 1e-9, f"reference on a jittered flat square (source {source}): Euclidean, "
                           f"worst relative error {err:.1e} ({secs:.2f} s)")
    # (b) the unit cube from a corner and from a face's centre
    verts, faces = cube(4)
    for name, point in (("a corner", (0.0, 0.0, 0.0)), ("a face centre", (0.5, 0.5, 0.0))):
        source = min(range(len(verts)), key=lambda i: math.dist(verts[i], point))
        d, secs = timed(verts, faces, source)
        want = [cube_distance(verts[source], p) for p in verts]
        err = worst_relative(d, want, skip={source})
        check(err <= 1e-9, f"reference on a 4x4-per-face cube from {name}: the unfolded shortest "
                           f"paths, worst relative error {err:.1e} ({secs:.2f} s)")
        check_bounds(f"the cube from {name}", verts, faces, source, d)
    # (d) a saddle: the cone's apex (angle sum above 2 pi) bends the paths
    verts, faces, polar, total = saddle_cone(24, 8, 0.6)
    for source in (1 + 5 * 24, 1 + 7 * 24 + 5):
        d, secs = timed(verts, faces, source)
        want = [cone_distance(polar[source], p, total) for p in polar]
        err = worst_relative(d, want, skip={source})
        through = sum(1 for w, p in zip(want, polar) if w == polar[source][0] + p[0] and p[0] > 0)
        check(err <= 1e-9, f"reference on a saddle cone (apex angle {total / math.pi:.2f} pi, "
                           f"{through} vertices reached through the apex): worst relative "
                           f"error {err:.1e} ({secs:.2f} s)")
    # (d) a reflex boundary corner
    verts, faces = l_plate(8, 0.3)
    source = min(range(len(verts)), key=lambda i: math.dist(verts[i], (2.0, 0.25, 0.0)))
    d, secs = timed(verts, faces, source)
    want = [l_distance(verts[source], p) for p in verts]
    err = worst_relative(d, want, skip={source})
    check(err <= 1e-9, f"reference on an L-shaped plate around its reflex corner: worst "
                       f"relative error {err:.1e} ({secs:.2f} s)")
    check_bounds("the L-shaped plate", verts, faces, source, d)


# ---- meshd against the reference ----

def write_obj(path, verts, faces):
    with open(path, "w", encoding="ascii") as f:
        for p in verts:
            f.write("v %.17g %.17g %.17g\n" % p)
        for a, b, c in faces:
            f.write(f"f {a + 1} {b + 1} {c + 1}\n")


def meshd(*args):
    p = subprocess.run([MESHD, *args], capture_output=True, text=True, timeout=120)
    if p.returncode != 0:
        raise RuntimeError(f"meshd {' '.join(args)}: exit {p.returncode}: {p.stderr.strip()[:300]}")
    return p.stdout


def check_consistent(name, verts, faces, source, exact):
    """The reference against itself: from the vertex farthest from `source`, the distance
    back is the same (symmetry), the triangle inequality holds at every vertex, and with
    every vertex made a pseudo-source nothing changes."""
    far = max((i for i in range(len(verts)) if exact[i] < math.inf), key=lambda i: exact[i])
    back, secs = timed(verts, faces, far)
    span = exact[far]
    sym = abs(back[source] - span) / span
    tri = max(max(exact[v] - span - back[v], back[v] - span - exact[v]) / span
              for v in range(len(verts)) if exact[v] < math.inf)
    check(sym <= 1e-9 and tri <= 1e-9,
          f"reference on {name}: symmetric between vertices {source} and {far} (relative "
          f"{sym:.1e}), triangle inequality through them at every vertex ({tri:+.1e})")
    every = exact_geodesic.distances(verts, faces, source, every_vertex_emits=True)
    diff = worst_relative(every, exact, skip={source})
    check(diff <= 1e-9, f"reference on {name}: the same with every vertex a pseudo-source "
                        f"(worst relative difference {diff:.1e})")


def compare(name, obj, source):
    """Run meshd's geodesic from `source` on the OBJ file and compare with the exact
    distances on the mesh meshd wrote back."""
    out = os.path.join(TMP, name.replace(" ", "-") + ".json")
    meshd("process", "geodesic", obj, out, "--param", f"sources={source}")
    with open(out) as f:
        res = json.load(f)
    flat, fl = res["vertices"], res["faces"]
    verts = [tuple(flat[3 * i:3 * i + 3]) for i in range(len(flat) // 3)]
    faces = [tuple(fl[3 * i:3 * i + 3]) for i in range(len(fl) // 3)]
    heat = res["fields"]["distance"]["data"]
    exact, secs = timed(verts, faces, source)
    windows = exact_geodesic.distances.last_stats["windows"]
    check_bounds(name, verts, faces, source, exact)
    check_consistent(name, verts, faces, source, exact)
    rel = [abs(h - e) / e for h, e in zip(heat, exact) if 0 < e < math.inf]
    # -1 in meshd's field exactly where the reference finds no path
    unreached = sum(1 for h, e in zip(heat, exact) if (h < 0) != (e == math.inf))
    mean, worst = sum(rel) / len(rel), max(rel)
    check(mean <= BOUNDS[name] and unreached == 0 and heat[source] == 0,
          f"meshd geodesic on {name} ({len(verts)} vertices, {len(faces)} faces, from vertex "
          f"{source}): mean relative error {100 * mean:.2f} % (bound {100 * BOUNDS[name]:.1f} %), "
          f"max {100 * worst:.1f} %"
          + (f", {unreached} vertices disagree on reachability" if unreached else "")
          + f"; reference {secs:.2f} s, {windows} windows")


def shared_simplified(name, file):
    src = os.path.join(SHARED, file)
    if not os.path.exists(src):
        print(f"  skip {name}: {src} not found (../shared/meshes is absent)")
        return None
    out = os.path.join(TMP, name + ".obj")
    meshd("process", "simplify", src, out, "--param", "target_faces=1500")
    return out


def main():
    if not os.access(MESHD, os.X_OK):
        print(f"  FAIL {MESHD} is not an executable")
        print("geodesic-exact: 0 passed, 1 failed")
        sys.exit(1)
    t0 = time.perf_counter()
    reference_checks()
    meshes = {
        "icosphere": icosphere(6),
        "torus": torus(40, 16),
        "bumpy sphere": icosphere(8, lambda p: 1 + 0.12 * math.sin(5 * p[0])
                                  * math.sin(4 * p[1] + 1) * math.cos(3 * p[2])),
        "bumpy plate": grid_plate(24, 0.25, lambda x, y: 0.08 * math.sin(3 * math.pi * x)
                                  * math.sin(3 * math.pi * y) + 0.03 * math.cos(7 * x + 5 * y)),
    }
    cases = []
    for name, (verts, faces) in meshes.items():
        path = os.path.join(TMP, name.replace(" ", "-") + ".obj")
        write_obj(path, verts, faces)
        cases.append((name, lambda path=path: path))
    for name, file in (("bunny", "stanford-bunny.obj"), ("fandisk", "fandisk.obj")):
        cases.append((name, lambda name=name, file=file: shared_simplified(name, file)))
    for name, make in cases:
        try:
            path = make()
            if path:
                compare(name, path, 0)
        except (RuntimeError, OSError, ValueError, KeyError, subprocess.TimeoutExpired) as e:
            check(False, f"meshd geodesic on {name}: {e}")
    print(f"  ({time.perf_counter() - t0:.1f} s in all)")
    print(f"geodesic-exact: {results['passed']} passed, {results['failed']} failed")
    sys.exit(1 if results["failed"] else 0)


if __name__ == "__main__":
    main()
