#!/usr/bin/env python3
"""Draw meshes as flat-shaded wireframes side by side in one PNG (standard library only),
for the README's before/after remeshing figures.

    tools/render_mesh.py OUT.png MESH.obj [MESH.obj ...] [--size 480] [--flip] [--zoom 1]
                         [--center X,Y] [--spin DEG]

Every panel is seen along the thinnest principal axis of the first mesh (--flip: from the
other side; --spin turns the picture in its plane), all at the same scale, so a remeshed
result lines up with its input; --zoom with --center (fractions of the panel, 0.5,0.5 the
middle) magnifies a detail. Edges are drawn where a pixel is within 0.6 pixel of its
triangle's side.
"""
import argparse
import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from render_uv import principal_frame, write_png  # noqa: E402


def read_obj(path):
    pos, faces = [], []
    with open(path) as f:
        for line in f:
            if line.startswith("v "):
                pos.append(tuple(float(x) for x in line.split()[1:4]))
            elif line.startswith("f "):
                idx = [int(x.split("/")[0]) - 1 for x in line.split()[1:]]
                for k in range(1, len(idx) - 1):
                    faces.append((idx[0], idx[k], idx[k + 1]))
    return pos, faces


def panel(pos, faces, frame, scale, size, zoom, center):
    c, (ex, ey, ez) = frame
    proj = [(sum((p[k] - c[k]) * ex[k] for k in range(3)), sum((p[k] - c[k]) * ey[k] for k in range(3)),
             sum((p[k] - c[k]) * ez[k] for k in range(3))) for p in pos]
    s = scale * zoom
    ox, oy = size * (0.5 + (0.5 - center[0]) * zoom), size * (0.5 + (0.5 - center[1]) * zoom)
    img = bytearray([255] * (size * size * 3))
    depth = [float("inf")] * (size * size)
    for t in faces:
        P = [proj[i] for i in t]
        X = [ox + q[0] * s for q in P]
        Y = [oy - q[1] * s for q in P]
        Z = [q[2] for q in P]
        den = (Y[1] - Y[2]) * (X[0] - X[2]) + (X[2] - X[1]) * (Y[0] - Y[2])
        if den == 0:
            continue
        xmin, xmax = int(max(0, min(X))), int(min(size - 1, max(X)) + 1)
        ymin, ymax = int(max(0, min(Y))), int(min(size - 1, max(Y)) + 1)
        if xmin > xmax or ymin > ymax:
            continue
        ux, uy, uz = (P[1][k] - P[0][k] for k in range(3))
        vx, vy, vz = (P[2][k] - P[0][k] for k in range(3))
        nx, ny, nz = uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx
        nn = math.sqrt(nx * nx + ny * ny + nz * nz) or 1.0
        lam = 0.35 + 0.65 * abs(nz) / nn
        fill = (int(230 * lam), int(200 * lam), int(150 * lam))
        # pixel distance to side i = l_i * 2A / |side i|
        area2 = abs(den)
        h = []
        for i in range(3):
            a, b = (i + 1) % 3, (i + 2) % 3
            ln = math.hypot(X[a] - X[b], Y[a] - Y[b]) or 1e-9
            h.append(area2 / ln)
        for y in range(ymin, ymax):
            sy = y + 0.5
            for x in range(xmin, xmax):
                sx = x + 0.5
                l0 = ((Y[1] - Y[2]) * (sx - X[2]) + (X[2] - X[1]) * (sy - Y[2])) / den
                l1 = ((Y[2] - Y[0]) * (sx - X[2]) + (X[0] - X[2]) * (sy - Y[2])) / den
                l2 = 1 - l0 - l1
                if l0 < 0 or l1 < 0 or l2 < 0:
                    continue
                z = l0 * Z[0] + l1 * Z[1] + l2 * Z[2]
                i = y * size + x
                if z < depth[i]:
                    depth[i] = z
                    edge = min(l0 * h[0], l1 * h[1], l2 * h[2]) < 0.6
                    img[3 * i:3 * i + 3] = bytes((40, 40, 60) if edge else fill)
    return img


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("out")
    ap.add_argument("meshes", nargs="+")
    ap.add_argument("--size", type=int, default=480)
    ap.add_argument("--flip", action="store_true")
    ap.add_argument("--zoom", type=float, default=1.0)
    ap.add_argument("--center", default="0.5,0.5")
    ap.add_argument("--spin", type=float, default=0.0)
    a = ap.parse_args()
    meshes = [read_obj(p) for p in a.meshes]
    c, (ex, ey, ez) = principal_frame(meshes[0][0])
    if a.flip:
        ex, ez = [-x for x in ex], [-x for x in ez]
    r = math.radians(a.spin)
    ex, ey = ([math.cos(r) * ex[k] + math.sin(r) * ey[k] for k in range(3)],
              [-math.sin(r) * ex[k] + math.cos(r) * ey[k] for k in range(3)])
    frame = (c, (ex, ey, ez))
    pos0 = meshes[0][0]
    ext = max(max(abs(sum((p[k] - c[k]) * e[k] for k in range(3))) for p in pos0) for e in (ex, ey)) or 1.0
    scale = (a.size - 16) / (2 * ext)
    center = tuple(float(x) for x in a.center.split(","))
    panels = [panel(p, f, frame, scale, a.size, a.zoom, center) for p, f in meshes]
    w = a.size * len(panels)
    rgb = bytearray(w * a.size * 3)
    for j, img in enumerate(panels):
        for y in range(a.size):
            rgb[3 * (y * w + j * a.size):3 * (y * w + (j + 1) * a.size)] = img[3 * y * a.size:3 * (y + 1) * a.size]
    write_png(a.out, w, a.size, rgb)


if __name__ == "__main__":
    main()
