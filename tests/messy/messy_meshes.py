#!/usr/bin/env python3
"""Generated meshes of the kinds pipelines get and ../shared/meshes does not have.

    messy_meshes.py DIR     # write every mesh of MESHES into DIR as NAME.obj

Each is deterministic (no random state) and small enough for every operation in a test:
  parts        a sphere, a torus, an open cylinder and one tiny lone triangle: 4 components
  pinched      two closed cones touching at their tips: one non-manifold vertex
  fin          a closed box with a fin (a flap of triangles) on one of its edges: an edge with
               three faces, and the flap's far edge a boundary
  degenerate   a wavy disk with zero-area triangles (vertices moved onto a neighbour) and
               needles (vertices moved almost onto an opposite edge), as quantization makes
  soup         a sphere with a quarter of its faces unwelded (own vertex copies 1e-9 apart):
               hundreds of one-triangle components beside the welded part
  slivers      a CAD-style closed cylinder: caps fanned from one rim vertex, sides one row of
               long triangles (aspect ratio over 50)
  misoriented  a sphere with every seventh face turned over
  coarse       a closed torus of 384 faces
"""
import math
import os
import sys


def obj(vertices, faces):
    lines = ["v %.17g %.17g %.17g" % tuple(v) for v in vertices]
    lines += ["f %d %d %d" % (a + 1, b + 1, c + 1) for a, b, c in faces]
    return "\n".join(lines) + "\n"


def icosphere(subdivisions, radius=1.0, center=(0, 0, 0)):
    t = (1 + 5 ** 0.5) / 2
    v = [(-1, t, 0), (1, t, 0), (-1, -t, 0), (1, -t, 0), (0, -1, t), (0, 1, t), (0, -1, -t), (0, 1, -t),
         (t, 0, -1), (t, 0, 1), (-t, 0, -1), (-t, 0, 1)]
    f = [(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4), (11, 10, 2),
         (10, 7, 6), (7, 1, 8), (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8), (3, 8, 9), (4, 9, 5), (2, 4, 11),
         (6, 2, 10), (8, 6, 7), (9, 8, 1)]
    v = [list(p) for p in v]
    for _ in range(subdivisions):
        mid, nf = {}, []

        def m(a, b):
            k = (min(a, b), max(a, b))
            if k not in mid:
                mid[k] = len(v)
                v.append([(v[a][i] + v[b][i]) / 2 for i in range(3)])
            return mid[k]
        for a, b, c in f:
            ab, bc, ca = m(a, b), m(b, c), m(c, a)
            nf += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
        f = nf
    out = []
    for p in v:
        n = math.sqrt(sum(x * x for x in p))
        out.append([center[i] + radius * p[i] / n for i in range(3)])
    return out, f


def torus(nu, nv, R=1.0, r=0.4, center=(0, 0, 0)):
    v = [[center[0] + (R + r * math.cos(2 * math.pi * j / nv)) * math.cos(2 * math.pi * i / nu),
          center[1] + (R + r * math.cos(2 * math.pi * j / nv)) * math.sin(2 * math.pi * i / nu),
          center[2] + r * math.sin(2 * math.pi * j / nv)] for i in range(nu) for j in range(nv)]
    f = []
    for i in range(nu):
        for j in range(nv):
            a, b = i * nv + j, ((i + 1) % nu) * nv + j
            c, d = ((i + 1) % nu) * nv + (j + 1) % nv, i * nv + (j + 1) % nv
            f += [(a, b, c), (a, c, d)]
    return v, f


def join(*meshes):
    v, f = [], []
    for mv, mf in meshes:
        base = len(v)
        v += [list(p) for p in mv]
        f += [tuple(base + i for i in t) for t in mf]
    return v, f


def cylinder(n, rows, r=0.5, h=2.0, center=(0, 0, 0)):
    """Open cylinder around z."""
    v = [[center[0] + r * math.cos(2 * math.pi * i / n), center[1] + r * math.sin(2 * math.pi * i / n),
          center[2] + h * k / rows] for k in range(rows + 1) for i in range(n)]
    f = []
    for k in range(rows):
        for i in range(n):
            a, b = k * n + i, k * n + (i + 1) % n
            f += [(a, b, b + n), (a, b + n, a + n)]
    return v, f


def parts():
    tri = ([[6, 0, 0], [6.01, 0, 0], [6, 0.01, 0]], [(0, 1, 2)])
    return join(icosphere(3), torus(48, 16, center=(3, 0, 0)), cylinder(32, 12, center=(0, 3, -1)), tri)


def cone(n, apex, base_z):
    v = [list(apex)] + [[0.8 * math.cos(2 * math.pi * i / n), 0.8 * math.sin(2 * math.pi * i / n), base_z]
                        for i in range(n)] + [[0, 0, base_z]]
    up = base_z < apex[2]
    f = []
    for i in range(n):
        a, b = 1 + i, 1 + (i + 1) % n
        f += [(0, a, b) if up else (0, b, a), (n + 1, b, a) if up else (n + 1, a, b)]
    return v, f


def pinched():
    v1, f1 = cone(40, (0, 0, 0), -1.5)
    v2, f2 = cone(40, (0, 0, 0), 1.5)
    # one vertex for both tips
    base = len(v1)
    v = v1 + v2[1:]
    f = f1 + [tuple(0 if i == 0 else base + i - 1 for i in t) for t in f2]
    return v, f


def grid(n, size, z=lambda x, y: 0.0):
    v = [[size * i / n, size * j / n, z(size * i / n, size * j / n)] for j in range(n + 1) for i in range(n + 1)]
    f = []
    for j in range(n):
        for i in range(n):
            a = j * (n + 1) + i
            f += [(a, a + 1, a + n + 2), (a, a + n + 2, a + n + 1)]
    return v, f


def fin():
    # a closed box: 6 faces of a 6x6 grid each, welded by rounding
    n, key, v, f = 6, {}, [], []

    def vid(p):
        k = tuple(round(c * 1e6) for c in p)
        if k not in key:
            key[k] = len(v)
            v.append(list(p))
        return key[k]
    for axis in range(3):
        for side in (0, 1):
            for j in range(n):
                for i in range(n):
                    def pt(a, b):
                        p = [0.0, 0.0, 0.0]
                        p[axis] = float(side)
                        p[(axis + 1) % 3], p[(axis + 2) % 3] = a / n, b / n
                        return vid(p)
                    q = [pt(i, j), pt(i + 1, j), pt(i + 1, j + 1), pt(i, j + 1)]
                    if side == 0:
                        q.reverse()
                    f += [(q[0], q[1], q[2]), (q[0], q[2], q[3])]
    # the fin: a flap leaving the box's edge x = 0, y = 0 (along z) outwards, diagonally
    edge = [vid([0.0, 0.0, k / n]) for k in range(n + 1)]
    outer = []
    for k in range(n + 1):
        outer.append(len(v))
        v.append([-0.5, -0.5, k / n])
    for k in range(n):
        f += [(edge[k], outer[k], outer[k + 1]), (edge[k], outer[k + 1], edge[k + 1])]
    return v, f


def degenerate():
    n = 30
    v, f = grid(n, 3.0, lambda x, y: 0.2 * math.sin(2 * x) * math.cos(2 * y))
    for j in range(2, n - 1, 5):
        for i in range(2, n - 1, 5):
            a = j * (n + 1) + i
            v[a] = list(v[a + 1])                   # onto its neighbour: two zero-area triangles
            b = a + 2 * (n + 1) + 2
            if b < len(v):                          # a needle: almost onto the diagonal below
                p, q = v[b - 1], v[b + n + 1]
                v[b] = [(p[c] + q[c]) / 2 + 1e-9 for c in range(3)]
    return v, f


def soup():
    v, f = icosphere(3)
    out_f = []
    for k, t in enumerate(f):
        if k % 4 == 0:  # this face gets its own copies, a hair away
            base = len(v)
            v += [[c + 1e-9 for c in v[i]] for i in t]
            out_f.append((base, base + 1, base + 2))
        else:
            out_f.append(t)
    used = sorted({i for t in out_f for i in t})
    remap = {old: new for new, old in enumerate(used)}
    return [v[i] for i in used], [tuple(remap[i] for i in t) for t in out_f]


def slivers():
    n, r, h = 48, 0.5, 3.0
    v = [[r * math.cos(2 * math.pi * i / n), r * math.sin(2 * math.pi * i / n), z] for z in (0, h) for i in range(n)]
    f = []
    for i in range(n):
        a, b = i, (i + 1) % n
        f += [(a, b, b + n), (a, b + n, a + n)]
    for i in range(1, n - 1):  # caps fanned from vertex 0 of each rim
        f += [(0, i + 1, i), (n, n + i, n + i + 1)]
    return v, f


def misoriented():
    v, f = icosphere(3)
    return v, [(a, c, b) if k % 7 == 0 else (a, b, c) for k, (a, b, c) in enumerate(f)]


def coarse():
    return torus(24, 8)


MESHES = {"parts": parts, "pinched": pinched, "fin": fin, "degenerate": degenerate, "soup": soup,
          "slivers": slivers, "misoriented": misoriented, "coarse": coarse}


def write_all(folder):
    paths = {}
    for name, make in MESHES.items():
        path = os.path.join(folder, name + ".obj")
        with open(path, "w", encoding="ascii") as out:
            out.write(obj(*make()))
        paths[name] = path
    return paths


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    os.makedirs(sys.argv[1], exist_ok=True)
    for name, path in write_all(sys.argv[1]).items():
        print(path)
