"""Meshes for the API tests, made inline or read from tests/data (so no test needs
../shared), and tiny readers of what the daemon sends back.

- OCTAHEDRON: tests/data/octahedron.obj; closed, 6 vertices, 8 faces, 12 edges, chi 2.
- icosphere(level): closed genus 0, 10*4^level + 2 vertices.
- grid(n): an open n x n square of quads split in two (a disk, one boundary loop).
- fan(n): two cones over a wavy ring of n vertices. Every vertex is within two rings of an
  apex of valence n, so every jet fit takes the engine's full neighbourhood (384 points):
  the slowest curvature per vertex there is, with a small upload. fan(300000) takes about
  5 s of curvature with method=fit on one core of the development machine.
- ply_binary(vertices, faces): a binary little-endian PLY of the same.
"""
import math
import os
import struct

DATA = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "data")
with open(os.path.join(DATA, "octahedron.obj"), encoding="ascii") as _f:
    OCTAHEDRON = _f.read()

OCTAHEDRON_V = [(1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1)]
OCTAHEDRON_F = [(0, 2, 4), (2, 1, 4), (1, 3, 4), (3, 0, 4), (2, 0, 5), (1, 2, 5), (3, 1, 5),
                (0, 3, 5)]


def obj_text(vertices, faces):
    out = ["v %.9g %.9g %.9g" % v for v in vertices]
    out += ["f %d %d %d" % (a + 1, b + 1, c + 1) for a, b, c in faces]
    return "\n".join(out) + "\n"


def icosphere_vf(level):
    t = (1 + 5 ** 0.5) / 2
    verts = [(-1, t, 0), (1, t, 0), (-1, -t, 0), (1, -t, 0), (0, -1, t), (0, 1, t),
             (0, -1, -t), (0, 1, -t), (t, 0, -1), (t, 0, 1), (-t, 0, -1), (-t, 0, 1)]
    verts = [tuple(c / math.sqrt(sum(x * x for x in v)) for c in v) for v in verts]
    faces = [(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4),
             (11, 10, 2), (10, 7, 6), (7, 1, 8), (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8),
             (3, 8, 9), (4, 9, 5), (2, 4, 11), (6, 2, 10), (8, 6, 7), (9, 8, 1)]
    for _ in range(level):
        cache = {}

        def mid(a, b):
            key = (a, b) if a < b else (b, a)
            if key not in cache:
                p = [(x + y) / 2 for x, y in zip(verts[a], verts[b])]
                n = math.sqrt(sum(x * x for x in p))
                verts.append(tuple(x / n for x in p))
                cache[key] = len(verts) - 1
            return cache[key]

        nf = []
        for a, b, c in faces:
            ab, bc, ca = mid(a, b), mid(b, c), mid(c, a)
            nf += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
        faces = nf
    return verts, faces


def icosphere(level):
    return obj_text(*icosphere_vf(level))


def grid_vf(n):
    verts = [(i / n, j / n, 0.1 * math.sin(3 * i / n) * math.cos(2 * j / n))
             for j in range(n + 1) for i in range(n + 1)]
    faces = []
    for j in range(n):
        for i in range(n):
            a = j * (n + 1) + i
            faces += [(a, a + 1, a + n + 2), (a, a + n + 2, a + n + 1)]
    return verts, faces


def grid(n):
    return obj_text(*grid_vf(n))


def fan(n):
    """OBJ bytes of the double fan described above (n ring vertices + 2 apexes)."""
    lines = ["# double fan: apexes of valence %d" % n, "v 0 0 1", "v 0 0 -1"]
    two_pi = 2 * math.pi
    lines += ["v %.6f %.6f %.6f" % (math.cos(two_pi * i / n), math.sin(two_pi * i / n),
                                    0.2 * math.sin(7 * two_pi * i / n)) for i in range(n)]
    for i in range(n):
        j = (i + 1) % n
        lines.append("f 1 %d %d" % (i + 3, j + 3))
        lines.append("f 2 %d %d" % (j + 3, i + 3))
    return ("\n".join(lines) + "\n").encode()


def ply_binary(vertices, faces):
    head = ("ply\nformat binary_little_endian 1.0\ncomment made by test_api.py\n"
            f"element vertex {len(vertices)}\nproperty double x\nproperty double y\n"
            f"property double z\nelement face {len(faces)}\n"
            "property list uchar int vertex_indices\nend_header\n").encode()
    body = b"".join(struct.pack("<ddd", *v) for v in vertices)
    body += b"".join(struct.pack("<Biii", 3, *f) for f in faces)
    return head + body


def obj_counts(text):
    """(vertex lines, face lines) of an OBJ text."""
    nv = nf = 0
    for line in text.splitlines():
        if line.startswith("v "):
            nv += 1
        elif line.startswith("f "):
            nf += 1
    return nv, nf


def ply_header(data):
    """The header lines of a PLY (bytes), or None when `data` is not a PLY."""
    if not data.startswith(b"ply\n") and not data.startswith(b"ply\r\n"):
        return None
    end = data.find(b"end_header")
    if end < 0:
        return None
    return data[:end].decode("ascii", errors="replace").splitlines()


def ply_element_count(header, name):
    for line in header:
        parts = line.split()
        if len(parts) == 3 and parts[0] == "element" and parts[1] == name:
            return int(parts[2])
    return None
