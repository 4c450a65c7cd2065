#!/usr/bin/env python3
"""Writes docs/scenes/test_card.png, the texture of docs/scenes/example.json: a 96 x 64 test
card (a checkerboard whose colours run red to blue across and dark to light down, a white border,
and a white arrow pointing up in the top left so a flipped picture shows). Plain zlib, no
imaging library. Usage: scripts/make_scene_texture.py [OUT.png]"""
import struct
import sys
import zlib

W, H, CELL = 96, 64, 8


def pixel(x, y):
    if x < 2 or y < 2 or x >= W - 2 or y >= H - 2:
        return (255, 255, 255)
    # An arrow in the top left cell block: a triangle over a stem.
    ax, ay = x - 14, y - 6
    if 0 <= ay < 8 and abs(ax) <= ay // 2:
        return (255, 255, 255)
    if 8 <= ay < 16 and abs(ax) <= 1:
        return (255, 255, 255)
    t = x / (W - 1)
    light = 0.35 + 0.65 * y / (H - 1)
    on = ((x // CELL) + (y // CELL)) % 2 == 0
    base = (1 - t, 0.3 + 0.4 * abs(t - 0.5), t) if on else (0.15, 0.15, 0.15)
    return tuple(int(round(255 * light * c)) for c in base)


def png(width, height, rows):
    raw = b"".join(b"\0" + bytes(v for p in row for v in p) for row in rows)

    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)

    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)) +
            chunk(b"sRGB", b"\0") + chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b""))


out = sys.argv[1] if len(sys.argv) > 1 else "docs/scenes/test_card.png"
with open(out, "wb") as f:
    f.write(png(W, H, [[pixel(x, y) for x in range(W)] for y in range(H)]))
