#!/usr/bin/env python3
"""Draw the uv layout of a parameterize result as a PNG (standard library only).

    tools/render_uv.py RESULT.json OUT.png [--size 800] [--checker 16]

RESULT.json is the JSON mesh form (`meshd process parameterize in.obj out.json`). Each
triangle is filled with a checkerboard evaluated at its uv (so the picture shows how the
texture would land on the layout: squares of even size mean low area distortion, square
corners mean low angle distortion); flipped triangles (negative signed uv area) are red;
the edges are drawn in dark grey.
"""
import argparse
import json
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


def render(mesh, size, checker, margin=8):
    uv = mesh["fields"]["uv"]["data"]
    faces = mesh["faces"]
    inner = size - 2 * margin
    img = bytearray([255] * (size * size * 3))

    def px(i):  # uv in [0,1]^2 to pixels, v up
        return margin + uv[2 * i] * inner, margin + (1 - uv[2 * i + 1]) * inner

    light, dark, red = (236, 180, 90), (70, 110, 170), (220, 30, 30)
    for f in range(len(faces) // 3):
        a, b, c = faces[3 * f:3 * f + 3]
        (x0, y0), (x1, y1), (x2, y2) = px(a), px(b), px(c)
        # signed area in uv (pixel y points down, so flip the sign)
        area = -((x1 - x0) * (y2 - y0) - (y1 - y0) * (x2 - x0))
        flipped = area < 0
        den = (y1 - y2) * (x0 - x2) + (x2 - x1) * (y0 - y2)
        if den == 0:
            continue
        xmin, xmax = int(max(0, min(x0, x1, x2))), int(min(size - 1, max(x0, x1, x2)) + 1)
        ymin, ymax = int(max(0, min(y0, y1, y2))), int(min(size - 1, max(y0, y1, y2)) + 1)
        for y in range(ymin, ymax):
            for x in range(xmin, xmax):
                sx, sy = x + 0.5, y + 0.5
                l0 = ((y1 - y2) * (sx - x2) + (x2 - x1) * (sy - y2)) / den
                l1 = ((y2 - y0) * (sx - x2) + (x0 - x2) * (sy - y2)) / den
                if l0 < 0 or l1 < 0 or l0 + l1 > 1:
                    continue
                u, v = (sx - margin) / inner, 1 - (sy - margin) / inner
                col = red if flipped else (light if (int(u * checker) + int(v * checker)) % 2 == 0 else dark)
                img[3 * (y * size + x):3 * (y * size + x) + 3] = bytes(col)
    # edges, one pixel wide, only where the triangles are big enough to see them
    if len(faces) // 3 <= 20000:
        for f in range(len(faces) // 3):
            t = faces[3 * f:3 * f + 3]
            for k in range(3):
                (xa, ya), (xb, yb) = px(t[k]), px(t[(k + 1) % 3])
                steps = int(max(abs(xb - xa), abs(yb - ya))) + 1
                for s in range(steps + 1):
                    x = int(xa + (xb - xa) * s / steps)
                    y = int(ya + (yb - ya) * s / steps)
                    if 0 <= x < size and 0 <= y < size:
                        i = 3 * (y * size + x)
                        img[i:i + 3] = bytes(max(0, p - 90) for p in img[i:i + 3])
    return img


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("result")
    ap.add_argument("png")
    ap.add_argument("--size", type=int, default=800)
    ap.add_argument("--checker", type=int, default=16)
    a = ap.parse_args()
    with open(a.result) as f:
        mesh = json.load(f)
    if "uv" not in mesh.get("fields", {}):
        sys.exit(f"{a.result}: no uv field (is it a parameterize result?)")
    write_png(a.png, a.size, a.size, render(mesh, a.size, a.checker))


if __name__ == "__main__":
    main()
