"""Projections of sampler dimensions: data, elementary-interval grids, pair discrepancies,
and their numpy rasterisation (no matplotlib; the Blender panel draws with this).

A 2-D projection of dimensions (I, J) of a sampler shows how well the pair is
stratified.  The elementary-interval grid divides axis I into b_I^a and axis
J into b_J^c cells, with b the dimension's base (2 for the base-2 nets, the
prime of a Halton dimension); a (0, m, 2)-net in base b puts exactly one of
its b^m points in every cell with a + c = m (Niederreiter 1992, Def. 4.1;
pbrt-v4 Sec. 8.6.1).  Cells whose count differs from n / (cells) are tinted,
so failures of stratification are visible at a glance.

The pairs matrix shows every pair of dimensions 0..D; each cell's background
is the pair's L2-star discrepancy T relative to the expected value for n
independent uniform points, sqrt(E[T^2]) = sqrt((2^-2 - 3^-2) / n) (Warnock's
formula, expectation over iid points): blue = better than random, red =
worse (correlated Halton dimensions, unscrambled artefacts).  Pairs whose
Pearson correlation is strong, |r| >= CORRELATION_FLAG = 0.5 (Cohen's "large"
correlation) and beyond 4 / sqrt(n) (4 standard deviations of r for
independent coordinates, so noise at small n is never flagged), are framed in
orange: e.g. Halton's high dimensions under a Cranley–Patterson rotation or a
digit shift, which move the points but keep the lattice that correlates the
pair (only digit permutations or Owen scrambling break it).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import raster
from ..common import sources

# log2 of the discrepancy ratio that saturates the heat-map colour.
HEAT_RANGE_LOG2 = 4.0
# |Pearson r| from which a pair is flagged as strongly correlated (and colour).
CORRELATION_FLAG = 0.5
FLAG_COLOR = (1.0, 0.55, 0.0, 1.0)


@dataclass
class Grid:
    """Elementary-interval grid: ``cells_x`` x ``cells_y`` boxes (b_I^a x b_J^c)."""

    base_x: int
    base_y: int
    digits_x: int
    digits_y: int

    @property
    def cells_x(self):
        return self.base_x ** self.digits_x

    @property
    def cells_y(self):
        return self.base_y ** self.digits_y

    def counts(self, pts):
        """(cells_y, cells_x) point counts, row 0 at the top (high y)."""
        # + 1e-9: a Halton value k / b^m sits exactly on a cell edge, but its double can round
        # just below it (2/3 -> 0.666...63); it belongs to the cell it starts.
        cx = np.clip(np.floor(pts[:, 0] * self.cells_x + 1e-9).astype(np.int64), 0, self.cells_x - 1)
        cy = np.clip(np.floor(pts[:, 1] * self.cells_y + 1e-9).astype(np.int64), 0, self.cells_y - 1)
        counts = np.zeros((self.cells_y, self.cells_x), np.int64)
        np.add.at(counts, (self.cells_y - 1 - cy, cx), 1)
        return counts

    def describe(self):
        return f"{self.base_x}^{self.digits_x} x {self.base_y}^{self.digits_y}"


def make_grid(sampler, dims, n, grid, split=None, options=()):
    """The elementary-interval grid for a projection.

    Parameters
    ----------
    sampler : str
    dims : (int, int)
    n : int
        Number of points (for ``grid="auto"``).
    grid : int, "auto" or None
        None: no grid.  M: M digits in all, ``split`` (default ceil(M/2)) of them
        on the x axis.  "auto": with equal bases M = floor(log_b n) (one point
        per cell for a net); with different bases (Halton) each axis gets about
        sqrt(n) cells in its own base.
    split : int, optional
        Digits on the x axis (0..M).
    options : tuple of (key, value), optional
        The sampler's options (a spec's ``options``: e.g. the Faure sequence's base).
    """
    if grid is None:
        return None
    bx, by = sources.dimension_base(sampler, dims[0], options), sources.dimension_base(sampler, dims[1], options)
    if grid == "auto":
        if bx == by:
            m = int(math.floor(math.log(n) / math.log(bx) + 1e-9))
            a = (m + 1) // 2 if split is None else split
            if not 0 <= a <= m:
                raise ValueError(f"--grid-split must be in 0..{m}, got {a}")
            return Grid(bx, by, a, m - a)
        # Different bases: the largest b_x^a * b_y^c <= n, preferring divisors of n
        # (n = 2^a 3^c Halton points fill such a grid exactly), then square cells.
        best = None
        for a in range(int(math.log(n) / math.log(bx) + 1e-9) + 1):
            for c in range(int(math.log(n) / math.log(by) + 1e-9) + 1):
                prod = bx ** a * by ** c
                if prod > n:
                    continue
                score = (n % prod == 0, prod, -abs(a * math.log(bx) - c * math.log(by)))
                if best is None or score > best[0]:
                    best = (score, a, c)
        return Grid(bx, by, best[1], best[2])
    m = int(grid)
    if m < 0 or m > 24:
        raise ValueError(f"--grid must be 'auto' or an integer in 0..24, got {grid}")
    a = (m + 1) // 2 if split is None else int(split)
    if not 0 <= a <= m:
        raise ValueError(f"--grid-split must be in 0..{m}, got {a}")
    if bx ** a * by ** (m - a) > 1 << 22:
        raise ValueError(f"--grid {m} gives {bx}^{a} x {by}^{m - a} cells, too many to draw")
    return Grid(bx, by, a, m - a)


def projection_points(spec, dims, n, *, seed=0, start=0):
    """Points of dimensions ``dims = (I, J)`` of a sampler: (n, 2) float64."""
    if n < 1:
        raise ValueError(f"-n must be >= 1, got {n}")
    i, j = dims
    sources.check_dimensions(spec, dims)
    pts = sources.points(spec, n, max(i, j) + 1, seed=seed, start=start)
    return np.ascontiguousarray(pts[:, [i, j]])


def pair_heat(pts, *, method="L2-star"):
    """(D, D) matrix of log2(discrepancy / random expectation) for every pair of columns.

    With ``method="L2-star"`` the reference is sqrt(5 / (36 n)), the RMS L2-star
    discrepancy of n iid uniform points in 2-D; for other methods the reference
    is the median over the pairs.  The diagonal is NaN.
    """
    d = pts.shape[1]
    n = pts.shape[0]
    raw = np.full((d, d), np.nan)
    if method == "L2-star":
        from ..analysis.pair_discrepancy import l2_star_2d      # O(n log n), equals the library's O(n^2) Warnock sum
        disc = l2_star_2d
    else:
        def disc(p):
            return sources.discrepancy(p, method)
    for i in range(d):
        for j in range(i + 1, d):
            raw[i, j] = raw[j, i] = disc(pts[:, [i, j]])
    if method == "L2-star":
        ref = math.sqrt(5.0 / (36.0 * n))
    else:
        vals = raw[np.isfinite(raw)]
        ref = float(np.median(vals)) if vals.size else 1.0
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.log2(raw / ref), raw


def pair_correlation(pts):
    """(D, D) Pearson correlation of every pair of columns (NaN on the diagonal
    and for constant columns)."""
    pts = np.asarray(pts, np.float64)
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    d = pts.shape[1]
    r = np.full((d, d), np.nan)
    if pts.shape[0] < 2:
        return r
    c = pts - pts.mean(axis=0)
    norm = np.sqrt((c * c).sum(axis=0))
    with np.errstate(divide="ignore", invalid="ignore"):
        r = (c.T @ c) / np.outer(norm, norm)
    r[~np.isfinite(r)] = np.nan
    np.fill_diagonal(r, np.nan)
    return r


def correlation_flag_threshold(n):
    """|r| from which a pair of n points is flagged: max(CORRELATION_FLAG, 4 / sqrt(n))."""
    return max(CORRELATION_FLAG, 4.0 / math.sqrt(max(n, 1)))


def correlated_pairs(pts):
    """[(i, j, r)] for the pairs i < j with |r| >= correlation_flag_threshold(n),
    strongest first."""
    r = pair_correlation(pts)
    n = int(np.all(np.isfinite(np.asarray(pts, np.float64)), axis=1).sum())
    t = correlation_flag_threshold(n)
    i, j = np.nonzero(np.triu(np.abs(np.nan_to_num(r)) >= t, 1))
    out = [(int(a), int(b), float(r[a, b])) for a, b in zip(i, j)]
    return sorted(out, key=lambda e: -abs(e[2]))


def default_radius(n):
    return 2 if n <= 1024 else (1 if n <= 16384 else 0)


def draw_projection(pts, *, size=640, grid=None, radius=None, marginals=True, bins=None, colors=None):
    """Rasterise a 2-D projection with 1-D marginals and an optional grid.

    Parameters
    ----------
    pts : ndarray, shape (n, 2)
        Points in [0, 1)^2 (x = first column).  Rows with NaN are skipped.
    size : int
        Canvas width = height in pixels (>= 64).
    grid : Grid, optional
        Elementary intervals to draw; cells with the wrong count are tinted red.
    radius : int, optional
        Point radius in pixels (default by n: 2, 1 or 0).
    marginals : bool
        Draw histograms of each coordinate above and to the right.
    bins : int, optional
        Histogram bins (default: the grid's cells, else 32).
    colors : ndarray (n, 4), optional
        Point colours (default: by index, dark = early).

    Returns
    -------
    canvas : Canvas
    area : PlotArea
        The square scatter area (for tests and overlays).
    """
    if size < 64:
        raise ValueError(f"--size must be >= 64 pixels, got {size}")
    pts = np.asarray(pts, np.float64)
    keep = np.all(np.isfinite(pts), axis=1)
    if colors is None:
        colors = raster.index_colors(pts.shape[0])
    pts, colors = pts[keep], np.asarray(colors)[keep]
    n = pts.shape[0]
    canvas = raster.Canvas(size, size)
    pad = max(size // 64, 3)
    marg = int(size * 0.14) if marginals else 0
    side = size - 2 * pad - (marg + pad if marginals else 0)
    area = raster.PlotArea(pad, pad + (marg + pad if marginals else 0), side, side)
    if grid is not None:
        counts = grid.counts(pts)
        expect = n / (grid.cells_x * grid.cells_y)
        if expect == int(expect):
            bad = np.argwhere(counts != int(expect))
            for r, c in bad:
                x0 = area.x0 + c * side // grid.cells_x
                x1 = area.x0 + (c + 1) * side // grid.cells_x
                y0 = area.y0 + r * side // grid.cells_y
                y1 = area.y0 + (r + 1) * side // grid.cells_y
                canvas.fill_rect(x0, y0, x1, y1, (1.0, 0.82, 0.82, 1.0))
        if grid.cells_x <= side // 2:
            for c in range(1, grid.cells_x):
                canvas.vline(area.x0 + c * side // grid.cells_x, area.y0, area.y0 + side, raster.LIGHT)
        if grid.cells_y <= side // 2:
            for r in range(1, grid.cells_y):
                canvas.hline(area.x0, area.x0 + side, area.y0 + r * side // grid.cells_y, raster.LIGHT)
    canvas.frame(area.x0 - 1, area.y0 - 1, area.x0 + side + 1, area.y0 + side + 1)
    px, py = area.pixel_index(pts[:, 0], pts[:, 1])
    canvas.stamp(px, py, colors, radius=default_radius(n) if radius is None else radius)
    if marginals and n:
        nb = bins or (grid.cells_x if grid is not None and grid.cells_x <= side // 2 else 32)
        nby = bins or (grid.cells_y if grid is not None and grid.cells_y <= side // 2 else 32)
        _hist_top(canvas, pts[:, 0], nb, area.x0, pad, side, marg)
        _hist_right(canvas, pts[:, 1], nby, area.x0 + side + pad, area.y0, marg, side)
    return canvas, area


def _hist_top(canvas, v, bins, x0, y0, width, height):
    h, _ = np.histogram(v, bins=bins, range=(0.0, 1.0))
    top = max(h.max(), 1)
    canvas.frame(x0 - 1, y0 - 1, x0 + width + 1, y0 + height + 1, raster.LIGHT)
    for k, c in enumerate(h):
        xa, xb = x0 + k * width // bins, x0 + (k + 1) * width // bins
        bar = int(round(c / top * (height - 2)))
        canvas.fill_rect(xa, y0 + height - bar, max(xb - 1, xa + 1), y0 + height, (0.35, 0.45, 0.7, 1.0))
    # expected count line (uniform)
    canvas.hline(x0, x0 + width, y0 + height - int(round(len(v) / bins / top * (height - 2))), (0.8, 0.2, 0.2, 1.0))


def _hist_right(canvas, v, bins, x0, y0, width, height):
    h, _ = np.histogram(v, bins=bins, range=(0.0, 1.0))
    top = max(h.max(), 1)
    canvas.frame(x0 - 1, y0 - 1, x0 + width + 1, y0 + height + 1, raster.LIGHT)
    for k, c in enumerate(h):
        # bin 0 (low y) at the bottom
        yb = y0 + height - k * height // bins
        ya = y0 + height - (k + 1) * height // bins
        bar = int(round(c / top * (width - 2)))
        canvas.fill_rect(x0, ya, x0 + bar, max(yb - 1, ya + 1), (0.35, 0.45, 0.7, 1.0))
    canvas.vline(x0 + int(round(len(v) / bins / top * (width - 2))), y0, y0 + height, (0.8, 0.2, 0.2, 1.0))


def draw_pairs(pts, heat, *, cell=None, radius=0, flag_correlated=True):
    """Rasterise the pairs matrix: cell (r, c) = scatter of dim c (x) vs dim r (y).

    Off-diagonal backgrounds encode ``heat`` (log2 discrepancy ratio, see
    :func:`pair_heat`) with a blue-white-red ramp saturating at
    +-HEAT_RANGE_LOG2; the diagonal shows each dimension's histogram.  With
    ``flag_correlated`` the cells of :func:`correlated_pairs` get a 3-pixel
    FLAG_COLOR frame.

    Returns
    -------
    canvas : Canvas
    cell : int
        Cell size in pixels (cells start at (1 + k * (cell + 1), ...)).
    """
    pts = np.asarray(pts, np.float64)
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    d = pts.shape[1]
    if cell is None:
        cell = int(min(160, max(48, 1024 // d)))
    size = d * (cell + 1) + 1
    canvas = raster.Canvas(size, size, background=raster.GREY)
    dark = (0.08, 0.08, 0.12, 1.0)
    n = pts.shape[0]
    dense = n > cell * cell // 8
    alpha = float(np.clip(0.35 * cell * cell / max(n, 1), 0.12, 1.0))
    for r in range(d):
        for c in range(d):
            x0, y0 = 1 + c * (cell + 1), 1 + r * (cell + 1)
            area = raster.PlotArea(x0, y0, cell, cell)
            if r == c:
                canvas.fill_rect(x0, y0, x0 + cell, y0 + cell, raster.WHITE)
                _hist_top(canvas, pts[:, c], min(16, cell // 3), x0, y0, cell, cell)
                continue
            v = heat[r, c]
            bg = raster.diverging(v / HEAT_RANGE_LOG2 if np.isfinite(v) else 0.0)
            canvas.fill_rect(x0, y0, x0 + cell, y0 + cell, (*bg, 1.0))
            px, py = area.pixel_index(pts[:, c], pts[:, r])
            if dense:
                # density shading: opacity grows with the number of points per pixel
                counts = np.zeros((cell, cell))
                np.add.at(counts, (py - y0, px - x0), 1.0)
                a = np.clip(counts * alpha, 0.0, 1.0)[..., None]
                block = canvas.rgba[y0:y0 + cell, x0:x0 + cell, :3]
                canvas.rgba[y0:y0 + cell, x0:x0 + cell, :3] = block * (1 - a) + np.asarray(dark[:3]) * a
            else:
                canvas.stamp(px, py, dark, radius=radius)
    if flag_correlated:
        for i, j, _ in correlated_pairs(pts):
            for r, c in ((i, j), (j, i)):
                x0, y0 = 1 + c * (cell + 1), 1 + r * (cell + 1)
                for k in range(min(3, cell // 4)):
                    canvas.frame(x0 + k, y0 + k, x0 + cell - k, y0 + cell - k, FLAG_COLOR)
    return canvas, cell
