#!/usr/bin/env python3
"""Draw a parameterize result as a PNG (standard library only): the surface with a
checkerboard texture at its uv, and the uv layout coloured by angle distortion.

    tools/render_uv.py RESULT.json OUT.png [--size 420] [--checker 16]

RESULT.json is the JSON mesh form (`meshd process parameterize in.obj out.json`).
Left: the surface seen along its thinnest principal axis, flat-shaded, with a checkerboard
evaluated at the interpolated uv -- even squares mean little area distortion, square
corners mean little angle distortion. Right: the uv layout, each triangle coloured by its
sigma1/sigma2 (white = conformal, red = 2 or more); folded triangles are black. An atlas
(a `chart` field with several charts) has each chart in its own hue, darker where the
angle distortion is larger.
"""
import argparse
import colorsys
import json
import math
import struct
import sys
import zlib


def write_png(path, width, height, rgb):
    rows = b"".join(b"\x00" + bytes(rgb[y * width * 3:(y + 1) * width * 3]) for y in range(height))

    def chunk(kind, data):
        return (struct.pack(">I", len(data)) + kind + data
                + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF))

    with open(path, "wb") as f:
        f.write(b"\x89PNG\r\n\x1a\n")
        f.write(chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)))
        f.write(chunk(b"IDAT", zlib.compress(rows, 6)))
        f.write(chunk(b"IEND", b""))


def raster(size, tris, shade):
    """Fill triangles given as ((x0, y0, z0), (x1, y1, z1), (x2, y2, z2), data) in pixel
    space, nearest z wins; shade(data, l0, l1, l2) gives the colour."""
    img = bytearray([255] * (size * size * 3))
    depth = [float("inf")] * (size * size)
    for (x0, y0, z0), (x1, y1, z1), (x2, y2, z2), data in tris:
        den = (y1 - y2) * (x0 - x2) + (x2 - x1) * (y0 - y2)
        if den == 0:
            continue
        xmin, xmax = int(max(0, min(x0, x1, x2))), int(min(size - 1, max(x0, x1, x2)) + 1)
        ymin, ymax = int(max(0, min(y0, y1, y2))), int(min(size - 1, max(y0, y1, y2)) + 1)
        for y in range(ymin, ymax):
            sy = y + 0.5
            for x in range(xmin, xmax):
                sx = x + 0.5
                l0 = ((y1 - y2) * (sx - x2) + (x2 - x1) * (sy - y2)) / den
                l1 = ((y2 - y0) * (sx - x2) + (x0 - x2) * (sy - y2)) / den
                l2 = 1 - l0 - l1
                if l0 < 0 or l1 < 0 or l2 < 0:
                    continue
                z = l0 * z0 + l1 * z1 + l2 * z2
                i = y * size + x
                if z < depth[i]:
                    depth[i] = z
                    img[3 * i:3 * i + 3] = bytes(shade(data, l0, l1, l2))
    return img


def principal_frame(pos):
    """Unit axes (largest, middle, smallest variance) of the points, by power iteration."""
    n = len(pos)
    c = [sum(p[k] for p in pos) / n for k in range(3)]
    cov = [[sum((p[a] - c[a]) * (p[b] - c[b]) for p in pos) for b in range(3)] for a in range(3)]
    axes = []
    for k in range(2):
        v = [1.0, 0.6, 0.3] if k == 0 else [0.2, 1.0, 0.5]
        for _ in range(200):
            w = [sum(cov[a][b] * v[b] for b in range(3)) for a in range(3)]
            for u in axes:
                d = sum(w[a] * u[a] for a in range(3))
                w = [w[a] - d * u[a] for a in range(3)]
            norm = math.sqrt(sum(x * x for x in w)) or 1.0
            v = [x / norm for x in w]
        axes.append(v)
    a, b = axes
    axes.append([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])
    return c, axes


def render(mesh, size, checker, margin=8):
    uv = mesh["fields"]["uv"]["data"]
    faces = mesh["faces"]
    verts = mesh["vertices"]
    nf = len(faces) // 3
    pos = [verts[3 * i:3 * i + 3] for i in range(len(verts) // 3)]
    inner = size - 2 * margin
    light, dark = (236, 180, 90), (70, 110, 170)

    # the surface, seen along its thinnest axis
    c, (ex, ey, ez) = principal_frame(pos)
    proj = [(sum((p[k] - c[k]) * ex[k] for k in range(3)), sum((p[k] - c[k]) * ey[k] for k in range(3)),
             sum((p[k] - c[k]) * ez[k] for k in range(3))) for p in pos]
    ext = max(max(abs(q[0]) for q in proj), max(abs(q[1]) for q in proj)) or 1.0
    scale = inner / (2 * ext)
    tris = []
    for f in range(nf):
        t = faces[3 * f:3 * f + 3]
        P = [proj[i] for i in t]
        # flat shading from the face normal in view space (towards the viewer: -z)
        ux, uy, uz = (P[1][k] - P[0][k] for k in range(3))
        vx, vy, vz = (P[2][k] - P[0][k] for k in range(3))
        nx, ny, nz = uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx
        nn = math.sqrt(nx * nx + ny * ny + nz * nz) or 1.0
        lam = 0.35 + 0.65 * abs(nz) / nn
        tris.append(tuple((size / 2 + q[0] * scale, size / 2 - q[1] * scale, q[2]) for q in P)
                    + ((t, lam),))

    def surface_colour(data, l0, l1, l2):
        t, lam = data
        u = l0 * uv[2 * t[0]] + l1 * uv[2 * t[1]] + l2 * uv[2 * t[2]]
        v = l0 * uv[2 * t[0] + 1] + l1 * uv[2 * t[1] + 1] + l2 * uv[2 * t[2] + 1]
        col = light if (int(u * checker) + int(v * checker)) % 2 == 0 else dark
        return [int(x * lam) for x in col]

    left = raster(size, tris, surface_colour)

    # the layout, coloured by each triangle's sigma1/sigma2 (from the per-vertex field)
    ad = mesh["fields"].get("angle_distortion", {}).get("data")
    chart = mesh["fields"].get("chart", {}).get("data")
    charts = int(max(chart)) + 1 if chart else 1
    tris = []
    for f in range(nf):
        t = faces[3 * f:3 * f + 3]
        P = [(margin + uv[2 * i] * inner, margin + (1 - uv[2 * i + 1]) * inner, 0.0) for i in t]
        area = -((P[1][0] - P[0][0]) * (P[2][1] - P[0][1]) - (P[1][1] - P[0][1]) * (P[2][0] - P[0][0]))
        d = sum(ad[i] for i in t) / 3 if ad else 1.0
        tris.append(tuple(P) + ((area < 0, d, int(chart[t[0]]) if chart else 0),))

    def layout_colour(data, l0, l1, l2):
        flipped, d, k = data
        if flipped:
            return (0, 0, 0)
        s = max(0.0, min(1.0, d - 1.0))  # 1 -> white, 2 or more -> red
        if charts > 1:  # an atlas: each chart its own hue, darker where distorted
            r, g, b = colorsys.hsv_to_rgb((k * 0.618034) % 1.0, 0.45, 1.0 - 0.5 * s)
            return (int(255 * r), int(255 * g), int(255 * b))
        return (255, int(255 * (1 - 0.85 * s)), int(255 * (1 - 0.85 * s)))

    right = raster(size, tris, layout_colour)
    # side by side
    out = bytearray()
    for y in range(size):
        out += left[3 * size * y:3 * size * (y + 1)] + right[3 * size * y:3 * size * (y + 1)]
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("result")
    ap.add_argument("png")
    ap.add_argument("--size", type=int, default=420)
    ap.add_argument("--checker", type=int, default=16)
    a = ap.parse_args()
    with open(a.result) as f:
        mesh = json.load(f)
    if "uv" not in mesh.get("fields", {}):
        sys.exit(f"{a.result}: no uv field (is it a parameterize result?)")
    write_png(a.png, 2 * a.size, a.size, render(mesh, a.size, a.checker))


if __name__ == "__main__":
    main()
