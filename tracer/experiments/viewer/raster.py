"""A small numpy rasteriser: points, lines, rectangles and PNG files, no matplotlib.

Used by the projection viewer's fast path and by the Blender add-on (whose
Python has no matplotlib).  A :class:`Canvas` holds float32 RGBA in [0, 1]
with row 0 at the top; :meth:`Canvas.to_uint8` / :func:`write_png` convert.
Coordinates map deterministically (``floor``), so tests can count pixels.

Colour maps are computed from formulas, not tables: D. A. Green's cubehelix
("A colour scheme for the display of astronomical intensity images", Bull.
Astr. Soc. India 39, 2011) for the index colouring, and a blue-white-red
diverging ramp for ratios.
"""
from __future__ import annotations

import struct
import zlib

import numpy as np

WHITE = (1.0, 1.0, 1.0, 1.0)
BLACK = (0.0, 0.0, 0.0, 1.0)
GREY = (0.55, 0.55, 0.55, 1.0)
LIGHT = (0.85, 0.85, 0.85, 1.0)


def cubehelix(t, *, start=0.5, rotations=-1.5, hue=1.2, gamma=1.0):
    """Green's cubehelix colour for fractions ``t`` in [0, 1] -> (..., 3) float in [0, 1]."""
    t = np.clip(np.asarray(t, np.float64), 0.0, 1.0)
    lg = t ** gamma
    amp = hue * lg * (1.0 - lg) / 2.0
    phi = 2.0 * np.pi * (start / 3.0 + rotations * t)
    c, s = np.cos(phi), np.sin(phi)
    rgb = np.stack([lg + amp * (-0.14861 * c + 1.78277 * s),
                    lg + amp * (-0.29227 * c - 0.90649 * s),
                    lg + amp * (1.97294 * c)], axis=-1)
    return np.clip(rgb, 0.0, 1.0)


def index_colors(n):
    """(n, 4) RGBA colours for point indices 0..n-1 (dark = early, light = late)."""
    t = 0.12 + 0.7 * (np.arange(n) / max(n - 1, 1))
    rgb = cubehelix(t)
    return np.concatenate([rgb, np.ones((n, 1))], axis=1).astype(np.float32)


def diverging(v):
    """v in [-1, 1] -> RGB: blue (-1), white (0), red (+1)."""
    v = np.clip(np.asarray(v, np.float64), -1.0, 1.0)
    w = 1.0 - np.abs(v)
    r = np.where(v > 0, 1.0, w * 0.9 + 0.1 * (1 + v))
    b = np.where(v < 0, 1.0, w * 0.9 + 0.1 * (1 - v))
    g = 0.25 + 0.75 * w
    r = np.where(v < 0, 0.25 + 0.75 * w, r)
    b = np.where(v > 0, 0.25 + 0.75 * w, b)
    return np.stack([r, g, b], axis=-1)


class Canvas:
    """An RGBA float32 image, row 0 at the top.

    Parameters
    ----------
    width, height : int
    background : tuple of 4 floats
    """

    def __init__(self, width, height, background=WHITE):
        if width < 1 or height < 1:
            raise ValueError(f"canvas size must be >= 1 x 1, got {width} x {height}")
        self.width, self.height = int(width), int(height)
        self.rgba = np.empty((self.height, self.width, 4), np.float32)
        self.rgba[:] = background

    def fill_rect(self, x0, y0, x1, y1, color):
        """Fill pixels x0 <= x < x1, y0 <= y < y1 (clipped)."""
        x0, x1 = max(int(x0), 0), min(int(x1), self.width)
        y0, y1 = max(int(y0), 0), min(int(y1), self.height)
        if x0 < x1 and y0 < y1:
            self.rgba[y0:y1, x0:x1] = color

    def hline(self, x0, x1, y, color):
        self.fill_rect(x0, y, x1, y + 1, color)

    def vline(self, x, y0, y1, color):
        self.fill_rect(x, y0, x + 1, y1, color)

    def frame(self, x0, y0, x1, y1, color=GREY):
        """One-pixel outline of the rectangle [x0, x1) x [y0, y1)."""
        self.hline(x0, x1, y0, color)
        self.hline(x0, x1, y1 - 1, color)
        self.vline(x0, y0, y1, color)
        self.vline(x1 - 1, y0, y1, color)

    def stamp(self, px, py, colors, radius=0):
        """Draw discs of ``radius`` pixels centred at integer pixels (px, py).

        ``colors`` is one RGBA tuple or an (n, 4) array; later points are drawn
        over earlier ones.  Pixels outside the canvas are dropped.
        """
        px = np.asarray(px, np.int64).ravel()
        py = np.asarray(py, np.int64).ravel()
        cols = np.asarray(colors, np.float32)
        if cols.ndim == 1:
            cols = np.broadcast_to(cols, (px.size, 4))
        r = int(radius)
        offsets = [(dx, dy) for dy in range(-r, r + 1) for dx in range(-r, r + 1) if dx * dx + dy * dy <= r * r + r]
        for dx, dy in offsets:
            x, y = px + dx, py + dy
            ok = (x >= 0) & (x < self.width) & (y >= 0) & (y < self.height)
            self.rgba[y[ok], x[ok]] = cols[ok]

    def polyline(self, xs, ys, color, width=1):
        """Connected line through float pixel coordinates (xs, ys), NaN breaks the line."""
        xs, ys = np.asarray(xs, np.float64), np.asarray(ys, np.float64)
        for i in range(len(xs) - 1):
            a, b = (xs[i], ys[i]), (xs[i + 1], ys[i + 1])
            if not (np.isfinite(a).all() and np.isfinite(b).all()):
                continue
            steps = int(max(abs(b[0] - a[0]), abs(b[1] - a[1])) * 2) + 1
            t = np.linspace(0.0, 1.0, steps + 1)
            px = np.floor(a[0] + t * (b[0] - a[0])).astype(np.int64)
            py = np.floor(a[1] + t * (b[1] - a[1])).astype(np.int64)
            self.stamp(px, py, color, radius=max(int(width) // 2, 0))

    def blit(self, x0, y0, image):
        """Copy an (h, w, 4) image with its top-left corner at (x0, y0) (clipped)."""
        h, w = image.shape[:2]
        xa, ya = max(x0, 0), max(y0, 0)
        xb, yb = min(x0 + w, self.width), min(y0 + h, self.height)
        if xa < xb and ya < yb:
            self.rgba[ya:yb, xa:xb] = image[ya - y0:yb - y0, xa - x0:xb - x0]

    def to_uint8(self):
        return (np.clip(self.rgba, 0.0, 1.0) * 255.0 + 0.5).astype(np.uint8)

    def to_blender_pixels(self):
        """Flat float32 RGBA, rows bottom-up, as ``Image.pixels.foreach_set`` wants."""
        return np.ascontiguousarray(self.rgba[::-1]).ravel()


class PlotArea:
    """Maps data coordinates of a rectangle of a canvas to pixels.

    Parameters
    ----------
    x0, y0, width, height : int
        The pixel rectangle (top-left corner and size).
    xlim, ylim : (float, float)
        Data range (y grows upwards).
    logx, logy : bool
        Logarithmic axes (data must be > 0).
    """

    def __init__(self, x0, y0, width, height, xlim=(0.0, 1.0), ylim=(0.0, 1.0), logx=False, logy=False):
        self.x0, self.y0, self.width, self.height = int(x0), int(y0), int(width), int(height)
        self.logx, self.logy = logx, logy
        self.xlim = tuple(np.log10(xlim)) if logx else tuple(map(float, xlim))
        self.ylim = tuple(np.log10(ylim)) if logy else tuple(map(float, ylim))

    def px(self, x):
        x = np.asarray(x, np.float64)
        if self.logx:
            with np.errstate(divide="ignore", invalid="ignore"):
                x = np.log10(x)
        span = self.xlim[1] - self.xlim[0] or 1.0
        return self.x0 + (x - self.xlim[0]) / span * self.width

    def py(self, y):
        y = np.asarray(y, np.float64)
        if self.logy:
            with np.errstate(divide="ignore", invalid="ignore"):
                y = np.log10(y)
        span = self.ylim[1] - self.ylim[0] or 1.0
        return self.y0 + (1.0 - (y - self.ylim[0]) / span) * self.height

    def pixel_index(self, x, y):
        """Integer pixel (column, row) of unit-square data, clamped inside the area.

        Column floor(x * width), row floor((1 - y) * height) -- a point at x = 1 - eps
        lands in the last column, never outside.
        """
        cx = np.minimum(np.floor(np.asarray(x) * self.width).astype(np.int64), self.width - 1)
        cy = np.minimum(np.floor((1.0 - np.asarray(y)) * self.height).astype(np.int64), self.height - 1)
        return self.x0 + np.maximum(cx, 0), self.y0 + np.maximum(cy, 0)


def png_bytes(rgba_uint8):
    """Encode an (h, w, 4) or (h, w, 3) uint8 array as PNG (zlib, filter 0)."""
    a = np.ascontiguousarray(rgba_uint8, dtype=np.uint8)
    if a.ndim != 3 or a.shape[2] not in (3, 4):
        raise ValueError(f"png_bytes expects (h, w, 3|4) uint8, got shape {a.shape}")
    h, w, c = a.shape
    raw = np.zeros((h, 1 + w * c), np.uint8)
    raw[:, 1:] = a.reshape(h, w * c)

    def chunk(tag, data):
        return struct.pack(">I", len(data)) + tag + data + struct.pack(">I", zlib.crc32(tag + data) & 0xFFFFFFFF)

    color_type = 6 if c == 4 else 2
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, color_type, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(raw.tobytes(), 6)) + chunk(b"IEND", b""))


def write_png(path, image):
    """Write a Canvas or an (h, w, 3|4) uint8 array as PNG, atomically."""
    from ..common.store import atomic_write_bytes
    data = image.to_uint8() if isinstance(image, Canvas) else image
    atomic_write_bytes(path, png_bytes(data))
    return path


def read_png(path):
    """Read an 8-bit RGB/RGBA non-interlaced PNG (any filter) into a uint8 array."""
    with open(path, "rb") as fh:
        data = fh.read()
    if data[:8] != b"\x89PNG\r\n\x1a\n":
        raise ValueError(f"{path}: not a PNG file")
    pos, idat, hdr = 8, b"", None
    while pos < len(data):
        ln, tag = struct.unpack(">I4s", data[pos:pos + 8])
        body = data[pos + 8:pos + 8 + ln]
        if tag == b"IHDR":
            hdr = struct.unpack(">IIBBBBB", body)
        elif tag == b"IDAT":
            idat += body
        pos += 12 + ln
    w, h, depth, ctype, _, _, interlace = hdr
    if depth != 8 or ctype not in (2, 6) or interlace:
        raise ValueError(f"{path}: only 8-bit RGB/RGBA non-interlaced PNG supported")
    c = 4 if ctype == 6 else 3
    raw = np.frombuffer(zlib.decompress(idat), np.uint8).reshape(h, 1 + w * c)
    out = np.zeros((h, w * c), np.int32)
    for y in range(h):
        f, line = raw[y, 0], raw[y, 1:].astype(np.int32)
        prev = out[y - 1] if y else np.zeros(w * c, np.int32)
        if f == 0:
            cur = line
        elif f == 2:
            cur = (line + prev) & 255
        elif f in (1, 3, 4):
            cur = np.zeros(w * c, np.int32)
            for i in range(w * c):
                left = cur[i - c] if i >= c else 0
                up = prev[i]
                ul = prev[i - c] if i >= c else 0
                if f == 1:
                    pred = left
                elif f == 3:
                    pred = (left + up) // 2
                else:
                    p = left + up - ul
                    pa, pb, pc = abs(p - left), abs(p - up), abs(p - ul)
                    pred = left if pa <= pb and pa <= pc else (up if pb <= pc else ul)
                cur[i] = (line[i] + pred) & 255
        else:
            raise ValueError(f"{path}: bad PNG filter {f}")
        out[y] = cur
    return out.astype(np.uint8).reshape(h, w, c)
