"""Exact polyhedral geodesic distances on a triangle mesh, a slow reference for the tests.

Window propagation after Chen and Han 1990 and Mitchell, Mount and Papadimitriou 1987, in
the practical form of Surazhsky, Surazhsky, Kirsanov, Gortler and Hoppe 2005 ("Fast exact
and approximate geodesics on meshes") and Xin and Wang 2009 ("Improving Chen and Han's
algorithm on the discrete geodesic problem", ICH).

A window is an interval [b0, b1] of an edge together with the position s of a
pseudo-source unfolded into the plane of the edge's frame and that source's distance
sigma: every point x of the interval is reached by a straight (unfolded) path of length
sigma + |s - x|. Windows are processed in a priority queue by their smallest distance; a
window crossing a face splits at the ray through the face's opposite vertex into at most
two children on the face's other edges, and gives that vertex its distance when the ray
falls inside it.

Pseudo-sources. A shortest path can pass through a vertex only where it has an angle of
at least pi on both sides: through saddles (angle sum above 2 pi), reflex boundary
corners (above pi), pinches and non-manifold or degenerate spots. Those vertices emit,
once their distance is final, a window over the opposite edge of every face around them.
Flat vertices (exactly 2 pi, or pi on a boundary) need not: the two children of a window
split at them already cover both sides. (The option every_vertex_emits checks that this
changes nothing.)

Pruning (ICH's filter, and MMP's trimming of windows against each other, in a form whose
safety is easy to see): a point x of a window is dropped when a real path known so far is
strictly shorter there: through an end point of the edge or the opposite vertex of the
face ahead (d(P) + |P x|, the segment P x lies in the face), or by any other window ever
queued on the same edge. A point of a shortest path is never dropped, since its window
gives it its true distance; everything else is bookkeeping. Comparisons keep a margin of
1e-12 of the longest edge in favour of the window, and the cut points are exact (roots of
a quadratic, refined by bisection), so rounding never removes a true path.

Distances are intrinsic (edge lengths only). Zero-area faces are not crossed (paths along
their edges still count). Pure Python, no dependencies: meant for meshes of a few
thousand vertices (about a second for 1,000).
"""
import heapq
import math

TWO_PI = 2.0 * math.pi


def _mesh_tables(vertices, faces):
    """Edges (a < b) with lengths and faces, per-vertex incident faces and pseudo-source
    flags, zero-area faces. Returns (edge_id, edge_len, edge_faces, vert_faces, pseudo,
    degenerate)."""
    nv = len(vertices)
    edge_id, edge_len, edge_faces = {}, [], []
    vert_faces = [[] for _ in range(nv)]
    angle = [0.0] * nv
    degenerate = [False] * len(faces)
    pseudo = [False] * nv

    def length(a, b):
        pa, pb = vertices[a], vertices[b]
        return math.sqrt((pa[0] - pb[0]) ** 2 + (pa[1] - pb[1]) ** 2 + (pa[2] - pb[2]) ** 2)

    for f, (i, j, k) in enumerate(faces):
        tri = (i, j, k)
        for c in range(3):
            a, b = tri[c], tri[(c + 1) % 3]
            key = (a, b) if a < b else (b, a)
            e = edge_id.get(key)
            if e is None:
                e = edge_id[key] = len(edge_len)
                edge_len.append(length(a, b))
                edge_faces.append([])
            edge_faces[e].append(f)
        for v in set(tri):
            vert_faces[v].append(f)
        lij, ljk, lki = length(i, j), length(j, k), length(k, i)
        # the squared area by Heron (intrinsic, like everything below)
        s = 0.5 * (lij + ljk + lki)
        q = s * (s - lij) * (s - ljk) * (s - lki)
        lmax = max(lij, ljk, lki)
        if i == j or j == k or k == i or q <= (1e-12 * lmax * lmax) ** 2:
            degenerate[f] = True
            for v in tri:
                pseudo[v] = True
            continue
        for v, l1, l2, lo in ((i, lij, lki, ljk), (j, ljk, lij, lki), (k, lki, ljk, lij)):
            cosv = (l1 * l1 + l2 * l2 - lo * lo) / (2.0 * l1 * l2)
            angle[v] += math.acos(max(-1.0, min(1.0, cosv)))

    boundary = [0] * nv
    for (a, b), e in edge_id.items():
        n = len(edge_faces[e])
        if n == 1:
            boundary[a] += 1
            boundary[b] += 1
        elif n > 2:  # a non-manifold edge: paths may change sheets at its ends
            pseudo[a] = pseudo[b] = True
    for v in range(nv):
        if not vert_faces[v] or pseudo[v]:
            continue
        if _fan_count(v, vert_faces[v], faces) > 1:
            pseudo[v] = True  # a pinch: paths between its fans go through v
        elif boundary[v] == 0:
            pseudo[v] = angle[v] > TWO_PI + 1e-9  # a saddle, not a flat vertex
        elif boundary[v] == 2:
            pseudo[v] = angle[v] > math.pi + 1e-9  # a reflex boundary corner
        else:
            pseudo[v] = True  # an odd boundary
    return edge_id, edge_len, edge_faces, vert_faces, pseudo, degenerate


def _fan_count(v, around, faces):
    """How many groups of the faces around v are linked through edges at v."""
    parent = {f: f for f in around}

    def root(f):
        while parent[f] != f:
            parent[f] = parent[parent[f]]
            f = parent[f]
        return f

    by_edge = {}
    for f in around:
        for w in faces[f]:
            if w != v:
                by_edge.setdefault(w, []).append(f)
    for fs in by_edge.values():
        for g in fs[1:]:
            parent[root(g)] = root(fs[0])
    return len({root(f) for f in around})


def _third(face, a, b):
    for w in face:
        if w != a and w != b:
            return w
    return None


def _apex(L, la, lb):
    """The third vertex of a triangle on (0, 0)-(L, 0), sides la from (0, 0) and lb from
    (L, 0), above the axis."""
    rx = (L * L + la * la - lb * lb) / (2.0 * L)
    return rx, math.sqrt(max(la * la - rx * rx, 0.0))


def _near(b0, b1, sx, sy):
    """Distance from s to the interval [b0, b1] of the x axis."""
    if sx < b0:
        return math.hypot(b0 - sx, sy)
    if sx > b1:
        return math.hypot(sx - b1, sy)
    return abs(sy)


def _ray_hits(b, sx, sy, ax, ay, ex, ey):
    """Where the ray from s through (b, 0) meets the side A + lam E, lam clamped to
    [0, 1]: lam = cross(s - A, d) / cross(E, d) with d = (b, 0) - s."""
    dx, dy = b - sx, -sy
    den = ex * dy - ey * dx
    if den == 0.0:
        return 0.0 if (sx - ax) * ex + (sy - ay) * ey < 0.0 else 1.0
    lam = ((sx - ax) * dy - (sy - ay) * dx) / den
    return 0.0 if lam < 0.0 else 1.0 if lam > 1.0 else lam


def _unbeaten(b0, b1, sx, sy, sigma, px, py, dp):
    """The pieces of [b0, b1] (points (t, 0)) where the window is not strictly beaten by a
    path of length dp + |p - x| (p a vertex of distance dp, or another window's source):
    sigma + |s - x| <= dp + |p - x|.

    The two sides can be equal only at roots of a quadratic in t (square
    |s - x| = |p - x| + k twice), or where its two roots merge (at k = 0 the single
    crossing of the bisector is a double root of the square): between consecutive such
    cuts a midpoint decides, and each change from kept to beaten is then found again by
    bisection on the unsquared comparison, so no kept point is lost to rounding."""
    if dp == math.inf:
        return [(b0, b1)]
    hypot = math.hypot

    def kept(t):
        return sigma + hypot(t - sx, sy) <= dp + hypot(t - px, py)

    k = dp - sigma
    alpha = sx * sx + sy * sy - px * px - py * py - k * k
    beta = 2.0 * (sx - px)
    # (alpha - beta t)^2 = 4 k^2 ((t - px)^2 + py^2)
    qa = beta * beta - 4.0 * k * k
    qb = -2.0 * alpha * beta + 8.0 * k * k * px
    qc = alpha * alpha - 4.0 * k * k * (px * px + py * py)
    cuts = []
    if qb != 0.0:
        cuts.append(-qc / qb)  # the root when qa vanishes
    if qa != 0.0:
        cuts.append(-0.5 * qb / qa)
        disc = qb * qb - 4.0 * qa * qc
        if disc > 0.0:
            sq = math.sqrt(disc)
            q = -0.5 * (qb + (sq if qb >= 0.0 else -sq))  # the stable pair of roots
            cuts.append(q / qa)
            if q != 0.0:
                cuts.append(qc / q)
    bounds = [b0] + sorted(t for t in cuts if b0 < t < b1) + [b1]
    # runs of equally classified sub-intervals: [t0, t1, kept, first midpoint, last one]
    runs = []
    for t0, t1 in zip(bounds, bounds[1:]):
        if t1 <= t0:
            continue
        m = 0.5 * (t0 + t1)
        keep = kept(m)
        if runs and runs[-1][2] == keep:
            runs[-1][1], runs[-1][4] = t1, m
        else:
            runs.append([t0, t1, keep, m, m])
    pieces = []
    for i, (t0, t1, keep, first, last) in enumerate(runs):
        if not keep:
            continue
        if i > 0:
            t0 = _change(kept, first, runs[i - 1][4])
        if i + 1 < len(runs):
            t1 = _change(kept, last, runs[i + 1][3])
        pieces.append((t0, t1))
    return pieces


def _change(kept, inside, outside):
    """The beaten point next to where kept() turns False, between a kept point `inside`
    and a beaten point `outside` (bisection to the last bits)."""
    for _ in range(64):
        mid = 0.5 * (inside + outside)
        if mid == inside or mid == outside:
            break
        if kept(mid):
            inside = mid
        else:
            outside = mid
    return outside


def distances(vertices, faces, source, every_vertex_emits=False):
    """Exact geodesic distance along the surface from vertex `source` to every vertex.

    vertices: sequence of (x, y, z); faces: sequence of (i, j, k) 0-based.
    every_vertex_emits: make every vertex a pseudo-source (slower; for checking that
    the saddle rule loses no path).
    Returns a list of floats, one per vertex: 0 at the source, math.inf where no path
    along the faces reaches (other components, vertices on no face).
    distances.last_stats holds the run's counts (windows queued, faces crossed, pseudo-
    source emissions)."""
    nv = len(vertices)
    if not 0 <= source < nv:
        raise ValueError(f"source {source} is not a vertex (0..{nv - 1})")
    faces = [tuple(f) for f in faces]
    edge_id, edge_len, edge_faces, vert_faces, pseudo, degenerate = _mesh_tables(vertices, faces)
    if every_vertex_emits:
        pseudo = [True] * nv
    sqrt, hypot, inf = math.sqrt, math.hypot, math.inf

    scale = max(edge_len) if edge_len else 1.0
    tol = 1e-12 * scale   # pruning margin, in favour of keeping a window
    tiny = 1e-13          # relative width below which a piece of window is dropped

    dist = [inf] * nv
    emitted = [inf] * nv  # the distance each pseudo-source last emitted at
    # every window ever queued on an edge, as (b0, b1, sx, |sy|, sigma): its distances to
    # the edge's points do not depend on the side it heads to
    on_edge = [[] for _ in edge_len]
    heap = []
    serial = 0            # ties in the heap break by insertion order
    stats = {"windows": 0, "crossed": 0, "emissions": 0}

    def relax(v, d):
        nonlocal serial
        if d < dist[v]:
            dist[v] = d
            if pseudo[v] and d < emitted[v] - tol:
                serial += 1
                heapq.heappush(heap, (d, serial, -1, v))

    def prune(e, a, b, b0, b1, sx, sy, sigma, since):
        """The pieces of window [b0, b1] of edge e = (a, b) that no real path known so far
        beats strictly: through an end point along the edge, or by another window of
        the edge (those from index `since` of on_edge[e] on)."""
        L = edge_len[e]
        pieces = [(b0, b1)]
        for px, dp in ((0.0, dist[a]), (L, dist[b])):
            if dp < inf:
                pieces = [q for c0, c1 in pieces
                          for q in _unbeaten(c0, c1, sx, sy, sigma, px, 0.0, dp + tol)]
        others = on_edge[e]
        for k in range(since, len(others)):
            if not pieces:
                break
            w0, w1, wx, wy, ws = others[k]
            out = []
            for c0, c1 in pieces:
                o0, o1 = max(c0, w0), min(c1, w1)
                if o1 <= o0:
                    out.append((c0, c1))
                    continue
                # cheap bounds before the exact cut: distances are convex along the edge
                near_w = ws + _near(o0, o1, wx, wy)
                far_self = sigma + max(hypot(o0 - sx, sy), hypot(o1 - sx, sy))
                if near_w + tol >= far_self:
                    out.append((c0, c1))
                    continue
                if c0 < o0:
                    out.append((c0, o0))
                far_w = ws + max(hypot(o0 - wx, wy), hypot(o1 - wx, wy))
                if far_w + tol >= sigma + _near(o0, o1, sx, sy):
                    out.extend(_unbeaten(o0, o1, sx, sy, sigma, wx, wy, ws + tol))
                if o1 < c1:
                    out.append((o1, c1))
            # the cut points of a cutter that beat nothing join up again
            pieces = []
            for c0, c1 in out:
                if pieces and pieces[-1][1] == c0:
                    pieces[-1] = (pieces[-1][0], c1)
                else:
                    pieces.append((c0, c1))
        return [(c0, c1) for c0, c1 in pieces if c1 - c0 > tiny * L]

    def push(e, a, b, g, b0, b1, sx, sy, sigma):
        """Queue what survives of window [b0, b1] on edge e = (a, b), a < b, heading into
        face g (source below the axis: sy < 0)."""
        nonlocal serial
        for c0, c1 in prune(e, a, b, b0, b1, sx, sy, sigma, 0):
            serial += 1
            stats["windows"] += 1
            on_edge[e].append((c0, c1, sx, -sy, sigma))
            heapq.heappush(heap, (sigma + _near(c0, c1, sx, sy), serial, e, a, b, g,
                                  c0, c1, sx, sy, sigma, len(on_edge[e])))

    def elen(a, b):
        return edge_len[edge_id[(a, b) if a < b else (b, a)]]

    def emit(v):
        """Vertex v (the source or a pseudo-source) at its final distance: its neighbours
        along the edges, and a window over the whole opposite edge of every face around
        it, heading away from that face."""
        sigma = dist[v]
        emitted[v] = sigma
        stats["emissions"] += 1
        for f in vert_faces[v]:
            for w in faces[f]:
                if w != v:
                    relax(w, sigma + elen(v, w))
        for f in vert_faces[v]:
            if degenerate[f]:
                continue
            a, b = sorted(w for w in faces[f] if w != v)
            e = edge_id[(a, b)]
            L = edge_len[e]
            vx, vy = _apex(L, elen(a, v), elen(b, v))
            for g in edge_faces[e]:
                if g != f and not degenerate[g]:
                    push(e, a, b, g, 0.0, L, vx, -vy, sigma)

    def child(x, px, y, py, pz, f, lam0, lam1, sx, sy, sigma):
        """The part [lam0, lam1] of side x -> y of face f (2D positions px, py; pz its third
        vertex) reached from s: in that edge's own frame (origin at its smaller vertex,
        f below the axis), queued into the faces beyond."""
        if x > y:
            x, px, y, py = y, py, x, px
            lam0, lam1 = 1.0 - lam1, 1.0 - lam0
        e = edge_id[(x, y)]
        L = edge_len[e]
        ex, ey = py[0] - px[0], py[1] - px[1]
        n = sqrt(ex * ex + ey * ey)
        ex, ey = ex / n, ey / n
        nx, ny = -ey, ex
        if (pz[0] - px[0]) * nx + (pz[1] - px[1]) * ny > 0.0:
            nx, ny = -nx, -ny
        dx, dy = sx - px[0], sy - px[1]
        csx, csy = dx * ex + dy * ey, dx * nx + dy * ny
        if csy >= 0.0:  # numerically grazing the side: no family of paths crosses it
            return
        for g in edge_faces[e]:
            if g != f and not degenerate[g]:
                push(e, x, y, g, lam0 * L, lam1 * L, csx, csy, sigma)

    def cross(a, b, r, g, L, rx, ry, tr, b0, b1, sx, sy, sigma):
        """Carry window [b0, b1] of edge (a, b) across face g (third vertex r at (rx, ry),
        its ray from s meeting the edge at tr): the part left of that ray onto side
        a -> r, the rest onto side r -> b."""
        stats["crossed"] += 1
        pa, pb, pr = (0.0, 0.0), (L, 0.0), (rx, ry)
        # a ray through r within rounding of an end of the window does not split it: the
        # sliver would pass r on the wrong side and breed slivers of its own
        snap = 1e-9 * L
        if tr < b0 + snap:
            tr = -inf
        elif tr > b1 - snap:
            tr = inf
        if tr > b0:
            l0 = _ray_hits(b0, sx, sy, 0.0, 0.0, rx, ry)
            l1 = 1.0 if tr < b1 else _ray_hits(b1, sx, sy, 0.0, 0.0, rx, ry)
            if l1 > l0:
                child(a, pa, r, pr, pb, g, l0, l1, sx, sy, sigma)
        if tr < b1:
            l0 = 0.0 if tr > b0 else _ray_hits(b0, sx, sy, rx, ry, L - rx, -ry)
            l1 = _ray_hits(b1, sx, sy, rx, ry, L - rx, -ry)
            if l1 > l0:
                child(r, pr, b, pb, pa, g, l0, l1, sx, sy, sigma)

    dist[source] = 0.0
    emit(source)
    while heap:
        item = heapq.heappop(heap)
        if item[2] < 0:  # a pseudo-source
            v = item[3]
            if emitted[v] > dist[v] + tol:
                emit(v)
            continue
        _, _, e, a, b, g, b0, b1, sx, sy, sigma, since = item
        L = edge_len[e]
        r = _third(faces[g], a, b)
        rx, ry = _apex(L, elen(a, r), elen(b, r))
        # where the ray from s through r meets the edge; r's distance first, so that the
        # cut against r below keeps what this window gives r
        tr = sx + (rx - sx) * (-sy) / (ry - sy)
        # paths found since the window was queued may beat parts of it by now
        for c0, c1 in prune(e, a, b, b0, b1, sx, sy, sigma, since):
            if c0 - 1e-10 * L <= tr <= c1 + 1e-10 * L:
                relax(r, sigma + hypot(rx - sx, ry - sy))
            for d0, d1 in _unbeaten(c0, c1, sx, sy, sigma, rx, ry, dist[r] + tol):
                cross(a, b, r, g, L, rx, ry, tr, d0, d1, sx, sy, sigma)
    distances.last_stats = stats
    return dist


distances.last_stats = {}
