#!/usr/bin/env python3
"""Writes small-head.phm: the smallest head model the load-time validation accepts, for tests
that need a loadable PHM but no real face (a UV sphere of radius 90 mm with single pole
vertices, centred 90 mm behind the nasion, the face region its front cap, 68 landmarks laid
out on the front like a face's). Format: tracking/phm/README.md. Run from this directory."""
import math
import struct
import zlib

R, RINGS, SEGS = 90.0, 12, 16
centre = (0.0, -R, 0.0)  # S_head: origin at the nasion, y anterior
verts, norms = [], []


def add(n):
    norms.append(n)
    verts.append(tuple(centre[i] + R * n[i] for i in range(3)))


add((0.0, 0.0, 1.0))  # north pole (superior)
for r in range(1, RINGS):
    th = math.pi * r / RINGS
    for s in range(SEGS):
        ph = 2 * math.pi * s / SEGS
        add((math.sin(th) * math.cos(ph), math.sin(th) * math.sin(ph), math.cos(th)))
add((0.0, 0.0, -1.0))  # south pole
south = len(verts) - 1
tris = []
for s in range(SEGS):
    tris.append((0, 1 + s, 1 + (s + 1) % SEGS))
for r in range(RINGS - 2):
    for s in range(SEGS):
        a = 1 + r * SEGS + s
        b = 1 + r * SEGS + (s + 1) % SEGS
        tris.append((a, a + SEGS, b))
        tris.append((b, a + SEGS, b + SEGS))
last = 1 + (RINGS - 2) * SEGS
for s in range(SEGS):
    tris.append((last + s, south, last + (s + 1) % SEGS))
face = [1 if n[1] > 0.5 else 0 for n in norms]
# 68 points on the front of the sphere, on a 17 x 4 grid spanning +-60 mm across, -70..+10 mm
# down (enough spread for the validation; not a face's layout).
lms = []
for i in range(68):
    x = -60.0 + 120.0 * (i % 17) / 16
    z = 10.0 - 80.0 * (i // 17) / 3
    y = centre[1] + math.sqrt(max(0.0, R * R - x * x - z * z))
    lms.append((x, y, z))
points = [("nasion", (0.0, 0.0, 0.0)), ("inion", (0.0, -2 * R, 0.0)),
          ("lpa", (-R, -R, -20.0)), ("rpa", (R, -R, -20.0)), ("Cz", (0.0, -R, R))]


def section(tag, payload):
    out = tag + struct.pack("<IQ", 0, len(payload)) + payload
    return out + b"\0" * ((-len(out)) % 4)


body = b"".join([
    section(b"META", b"small-head"),
    section(b"VERT", b"".join(struct.pack("<3f", *v) for v in verts)),
    section(b"NORM", b"".join(struct.pack("<3f", *n) for n in norms)),
    section(b"TRIS", b"".join(struct.pack("<3I", *t) for t in tris)),
    section(b"FACE", bytes(face)),
    section(b"LM68", b"".join(struct.pack("<3d", *p) for p in lms)),
    section(b"NPTS", struct.pack("<I", len(points)) + b"".join(
        name.encode().ljust(16, b"\0") + struct.pack("<3d", *p) for name, p in points)),
    section(b"PROV", b'{"source":"synthetic","model":"make-small-head.py"}'),
])
size = 28 + len(body)
head = b"NASNPHM\0" + struct.pack("<IIQ", 1, 8, size)
crc = zlib.crc32(body) & 0xFFFFFFFF
with open("small-head.phm", "wb") as f:
    f.write(head + struct.pack("<I", crc) + body)
print(f"small-head.phm: {len(verts)} vertices, {len(tris)} triangles, {sum(face)} face, {size} B")
