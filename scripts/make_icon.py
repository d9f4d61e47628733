#!/usr/bin/env python3
"""Writes assets/icon.png, the viewer's window icon: a checkerboard receding to the horizon
(what the viewer filters) with one pixel's footprint outlined on it. Standard library only
(zlib + struct), so the repository ships no third-party image."""
import struct
import zlib
from pathlib import Path

SIZE = 64


def footprint_quad():
    # A trapezoid on the board: a pixel's projection, wider near the viewer.
    return [(22.0, 30.0), (40.0, 30.0), (46.0, 44.0), (16.0, 44.0)]


def inside(poly, x, y):
    n, hit = len(poly), False
    for i in range(n):
        (x0, y0), (x1, y1) = poly[i], poly[(i + 1) % n]
        if (y0 > y) != (y1 > y) and x < x0 + (y - y0) * (x1 - x0) / (y1 - y0):
            hit = not hit
    return hit


def near_edge(poly, x, y, width=1.2):
    for i in range(len(poly)):
        (x0, y0), (x1, y1) = poly[i], poly[(i + 1) % len(poly)]
        dx, dy = x1 - x0, y1 - y0
        t = max(0.0, min(1.0, ((x - x0) * dx + (y - y0) * dy) / (dx * dx + dy * dy)))
        if (x - x0 - t * dx) ** 2 + (y - y0 - t * dy) ** 2 < width * width:
            return True
    return False


def pixel(x, y):
    horizon = 18.0
    if y < horizon:
        return (40, 44, 64, 255)
    # Perspective ground: v grows like 1/depth, u spreads with depth.
    depth = 40.0 / (y - horizon + 0.5)
    u = (x - SIZE / 2) * depth / 8.0
    v = depth * 4.0
    dark = (int(u // 1) + int(v // 1)) % 2 == 0
    quad = footprint_quad()
    if near_edge(quad, x + 0.5, y + 0.5):
        return (255, 210, 40, 255)
    c = 70 if dark else 220
    if inside(quad, x + 0.5, y + 0.5):
        return (min(255, c + 30), min(255, c + 20), max(0, c - 40), 255)
    return (c, c, c, 255)


def png(width, height, rows):
    raw = b"".join(b"\x00" + bytes(v for px in row for v in px) for row in rows)

    def chunk(kind, data):
        body = kind + data
        return struct.pack(">I", len(data)) + body + struct.pack(">I", zlib.crc32(body) & 0xFFFFFFFF)

    header = struct.pack(">IIBBBBB", width, height, 8, 6, 0, 0, 0)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header)
            + chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b""))


def main():
    rows = [[pixel(x, y) for x in range(SIZE)] for y in range(SIZE)]
    out = Path(__file__).resolve().parent.parent / "assets" / "icon.png"
    out.parent.mkdir(exist_ok=True)
    out.write_bytes(png(SIZE, SIZE, rows))
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
