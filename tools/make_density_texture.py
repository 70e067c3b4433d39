#!/usr/bin/env python3
"""Writes assets/scenes/smoke_16.f32: a 16^3 density texture (raw little-endian f32, x
fastest) of three soft blobs, for the textured box of fog_volumes.toml. Deterministic."""
import math
import struct
import sys

N = 16
BLOBS = [((0.3, 0.35, 0.4), 0.22, 1.6), ((0.65, 0.6, 0.55), 0.25, 1.2), ((0.5, 0.8, 0.3), 0.15, 2.0)]


def density(x, y, z):
    d = 0.0
    for (cx, cy, cz), r, a in BLOBS:
        q = ((x - cx) ** 2 + (y - cy) ** 2 + (z - cz) ** 2) / (r * r)
        d += a * math.exp(-q)
    return d


def main(path):
    out = bytearray()
    for k in range(N):
        for j in range(N):
            for i in range(N):
                out += struct.pack("<f", density((i + 0.5) / N, (j + 0.5) / N, (k + 0.5) / N))
    with open(path, "wb") as f:
        f.write(out)


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "assets/scenes/smoke_16.f32")
