#!/usr/bin/env python3
"""Writes the floor images of the ground cases into floors/ (standard library only; the
committed PNGs are its output, byte for byte). Each image's pixels are listed here row by
row as an image viewer shows them: row 0 is the top of the picture. ARGoS (FreeImage) counts
rows from the bottom, so row 0 lies along the arena's +y edge.

    make_floors.py          # rewrite floors/*.png
"""

import os
import struct
import zlib

HERE = os.path.dirname(os.path.abspath(__file__))

W, K, R, G, B = (255, 255, 255), (0, 0, 0), (255, 0, 0), (0, 255, 0), (0, 0, 255)
Y, C, M = (255, 255, 0), (0, 255, 255), (255, 0, 255)

# 8x8 RGB over a 4x4 m arena: 0.5 m pixels. Rows 0-1 a black/white checker with colours,
# rows 2-3 greys (229 is ARGoS's GRAY90; 127/128 straddle the base sensors' 0.5 threshold),
# rows 4-5 mixed colours, rows 6-7 two 2x2 black and white blocks with sharp edges.
PATTERN = [
    [W, K, W, K, R, G, B, Y],
    [K, W, K, W, C, M, (255, 140, 0), (160, 32, 240)],
    [(g, g, g) for g in (0, 32, 64, 96, 127, 128, 192, 224)],
    [(g, g, g) for g in (229, 255, 1, 254, 100, 200, 50, 150)],
    [(10, 200, 50), (200, 10, 50), (50, 10, 200), (128, 128, 0),
     (0, 128, 128), (128, 0, 128), (1, 2, 3), (250, 251, 252)],
    [(64, 128, 192), (192, 128, 64), (33, 66, 99), (99, 66, 33),
     (255, 254, 253), (3, 2, 1), (17, 170, 85), (85, 170, 17)],
    [K, K, W, W, K, K, W, W],
    [K, K, W, W, K, K, W, W],
]

# 6x4 8-bit greyscale (FreeImage loads it with a palette: the 8-bit path of the floor).
GREY = [
    [0, 51, 102, 153, 204, 255],
    [255, 204, 153, 102, 51, 0],
    [127, 128, 129, 126, 130, 125],
    [10, 20, 30, 240, 245, 250],
]

# 16x16 1-bit black and white checker (0.25 m squares over 4x4 m), the top-left square black.
CHECKER = [[(i + j) % 2 for i in range(16)] for j in range(16)]

# 2x2 RGBA: ARGoS reads red, green and blue and ignores alpha.
RGBA = [
    [(255, 0, 0, 0), (0, 255, 0, 128)],
    [(0, 0, 255, 255), (200, 100, 50, 10)],
]

PLAIN = [[(120, 180, 60)]]


def chunk(kind, data):
    body = kind + data
    return struct.pack(">I", len(data)) + body + struct.pack(">I", zlib.crc32(body) & 0xFFFFFFFF)


def png(path, width, height, colour_type, bit_depth, rows):
    """rows: one bytes object per scanline (without the filter byte)."""
    raw = b"".join(b"\x00" + r for r in rows)
    data = b"\x89PNG\r\n\x1a\n"
    data += chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, bit_depth, colour_type, 0, 0, 0))
    data += chunk(b"IDAT", zlib.compress(raw, 9))
    data += chunk(b"IEND", b"")
    with open(path, "wb") as f:
        f.write(data)


def bits(row):
    out = bytearray((len(row) + 7) // 8)
    for i, v in enumerate(row):
        if v:
            out[i // 8] |= 0x80 >> (i % 8)
    return bytes(out)


def main():
    d = os.path.join(HERE, "floors")
    os.makedirs(d, exist_ok=True)
    png(os.path.join(d, "pattern_8x8.png"), 8, 8, 2, 8,
        [bytes(v for px in row for v in px) for row in PATTERN])
    png(os.path.join(d, "grey_6x4.png"), 6, 4, 0, 8, [bytes(row) for row in GREY])
    png(os.path.join(d, "checker_16x16_1bit.png"), 16, 16, 0, 1, [bits(row) for row in CHECKER])
    png(os.path.join(d, "rgba_2x2.png"), 2, 2, 6, 8,
        [bytes(v for px in row for v in px) for row in RGBA])
    png(os.path.join(d, "plain_1x1.png"), 1, 1, 2, 8,
        [bytes(v for px in row for v in px) for row in PLAIN])


if __name__ == "__main__":
    main()
