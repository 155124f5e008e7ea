"""Matplotlib front-end of the projection viewer (static PNGs and the interactive window).

matplotlib is imported inside the functions only.  The static figures use the
object-oriented API on an Agg canvas; the interactive window needs pyplot and
a GUI backend, and :func:`build_interactive` also works on any Figure so the
slider logic is testable without a display.
"""
from __future__ import annotations

import math
import os

import numpy as np

from . import projection, raster
from ..common.figure_layout import wrap_title


def _figure(w, h, dpi=100):
    from matplotlib.figure import Figure
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    fig = Figure(figsize=(w, h), dpi=dpi)
    FigureCanvasAgg(fig)
    return fig


def _layout(fig):
    gs = fig.add_gridspec(2, 3, width_ratios=(5, 1, 0.18), height_ratios=(1, 5), wspace=0.05, hspace=0.05,
                          left=0.11, right=0.9, bottom=0.1, top=0.9)
    ax = fig.add_subplot(gs[1, 0])
    top = fig.add_subplot(gs[0, 0], sharex=ax)
    right = fig.add_subplot(gs[1, 1], sharey=ax)
    cax = fig.add_subplot(gs[1, 2])
    return ax, top, right, cax


def _draw(ax, top, right, pts, grid, xlabel, ylabel, title):
    n = pts.shape[0]
    ax.clear()
    top.clear()
    right.clear()
    if grid is not None:
        counts = grid.counts(pts)
        expect = n / (grid.cells_x * grid.cells_y)
        if expect == int(expect) and grid.cells_x * grid.cells_y <= 65536:
            bad = np.argwhere(counts != int(expect))
            for r, c in bad:
                ax.add_patch(_rect(c / grid.cells_x, 1 - (r + 1) / grid.cells_y, 1 / grid.cells_x,
                                   1 / grid.cells_y))
        if grid.cells_x <= 256:
            for c in range(1, grid.cells_x):
                ax.axvline(c / grid.cells_x, color="0.8", lw=0.5, zorder=0)
        if grid.cells_y <= 256:
            for r in range(1, grid.cells_y):
                ax.axhline(r / grid.cells_y, color="0.8", lw=0.5, zorder=0)
    size = 12.0 if n <= 256 else (4.0 if n <= 4096 else 0.6)
    sc = ax.scatter(pts[:, 0], pts[:, 1], c=np.arange(n), cmap="viridis", s=size, lw=0, rasterized=n > 4096)
    ax.set_xlim(0, 1)
    ax.set_ylim(0, 1)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    nbx = grid.cells_x if grid is not None and grid.cells_x <= 128 else 32
    nby = grid.cells_y if grid is not None and grid.cells_y <= 128 else 32
    top.hist(pts[:, 0], bins=nbx, range=(0, 1), color="#5a73b3")
    top.axhline(n / nbx, color="#c33", lw=0.8)
    right.hist(pts[:, 1], bins=nby, range=(0, 1), orientation="horizontal", color="#5a73b3")
    right.axvline(n / nby, color="#c33", lw=0.8)
    top.tick_params(labelbottom=False, labelsize=7)
    # the counts above the right marginal, in the empty corner: at its foot they would run
    # into the main axes' last x tick label
    right.xaxis.tick_top()
    right.tick_params(labelleft=False, labelsize=7)
    top.set_title(wrap_title(title, top.get_position().width * top.figure.get_figwidth()), fontsize=10)
    return sc


def _rect(x, y, w, h):
    from matplotlib.patches import Rectangle
    return Rectangle((x, y), w, h, facecolor="#fbd0d0", edgecolor="none", zorder=0)


def projection_figure(pts, *, grid=None, xlabel="", ylabel="", title="", size_in=6.4):
    """Static figure: scatter coloured by index, 1-D marginals, optional grid."""
    fig = _figure(size_in, size_in)
    ax, top, right, cax = _layout(fig)
    sc = _draw(ax, top, right, pts, grid, xlabel, ylabel, title)
    cb = fig.colorbar(sc, cax=cax)
    cb.set_label("sample index", fontsize=8)
    cb.ax.tick_params(labelsize=7)
    return fig


def pairs_figure(pts, heat, *, labels, title, method, note=""):
    """Pairs matrix: the numpy-rasterised matrix shown with labels and a colour bar;
    ``note`` (e.g. the strongly correlated pairs, framed in the matrix) below it."""
    canvas, cell = projection.draw_pairs(pts, heat)
    d = pts.shape[1]
    inch = max(5.0, min(14.0, canvas.width / 100 + 1.5))
    fig = _figure(inch + 0.8, inch)
    ax = fig.add_axes([0.1, 0.08, 0.78 * inch / (inch + 0.8), 0.84])
    ax.imshow(canvas.to_uint8(), interpolation="nearest")
    centres = [1 + k * (cell + 1) + cell / 2 for k in range(d)]
    ax.set_xticks(centres)
    ax.set_yticks(centres)
    ax.set_xticklabels(labels, fontsize=7, rotation=90 if d > 8 else 0)
    ax.set_yticklabels(labels, fontsize=7)
    ax.set_title(wrap_title(title, 0.78 * inch), fontsize=10)
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize, LinearSegmentedColormap
    ramp = raster.diverging(np.linspace(-1, 1, 65))
    cmap = LinearSegmentedColormap.from_list("sl_div", ramp)
    cax = fig.add_axes([0.9, 0.2, 0.02, 0.6])
    cb = fig.colorbar(ScalarMappable(Normalize(-projection.HEAT_RANGE_LOG2, projection.HEAT_RANGE_LOG2), cmap),
                      cax=cax)
    if method == "t-value":
        cb.set_label("t of the pair - median pair t", fontsize=8)
    else:
        ref = "random points" if method == "L2-star" else "median pair"
        cb.set_label(f"log2({method} discrepancy / {ref})", fontsize=8)
    if note:
        fig.text(0.02, 0.015, wrap_title(note, 0.96 * (inch + 0.8), 7), fontsize=7, va="bottom",
                 color=projection.FLAG_COLOR[:3])
    return fig


def save(fig, path):
    """Write ``fig`` as PNG (:func:`.figure_layout.save`, the one writer of every figure)."""
    from ..common import figure_layout
    return figure_layout.save(fig, path)


class InteractiveState:
    """The slider-driven viewer: holds the figure and redraws on changes."""

    def __init__(self, fig, spec, *, dims, n, seed, start, grid, max_dim):
        from matplotlib.widgets import Slider
        self.fig, self.spec, self.start, self.grid_arg = fig, spec, start, grid
        self.ax, self.top, self.right, self.cax = _layout(fig)
        fig.subplots_adjust(bottom=0.3)
        sl = {}
        specs = [("dim I", 0, max_dim, dims[0]), ("dim J", 0, max_dim, dims[1]),
                 ("log2 n", 0, 16, int(round(math.log2(max(n, 1))))), ("seed", 0, 99, seed)]
        for k, (name, lo, hi, v) in enumerate(specs):
            a = fig.add_axes([0.15, 0.18 - k * 0.045, 0.6, 0.03])
            sl[name] = Slider(a, name, lo, hi, valinit=v, valstep=1)
            sl[name].on_changed(self.update)
        self.sliders = sl
        self.scatter = None
        self.update(None)

    def values(self):
        s = self.sliders
        return (int(s["dim I"].val), int(s["dim J"].val)), 2 ** int(s["log2 n"].val), int(s["seed"].val)

    def update(self, _):
        dims, n, seed = self.values()
        pts = projection.projection_points(self.spec, dims, n, seed=seed, start=self.start)
        grid = projection.make_grid(self.spec.sampler, dims, n, self.grid_arg, options=self.spec.options)
        title = f"{self.spec.label}  dims {dims[0]},{dims[1]}  n={n}  seed={seed}"
        self.points = pts
        self.scatter = _draw(self.ax, self.top, self.right, pts, grid, f"dimension {dims[0]}",
                             f"dimension {dims[1]}", title)
        self.fig.canvas.draw_idle()
        return pts


def has_display():
    """True when a GUI window can be opened (a display exists and a GUI backend is usable)."""
    import sys
    if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        return False
    return True


def run_interactive(spec, *, dims, n, seed, start, grid, max_dim):
    """Open the interactive window (blocks until it is closed)."""
    if not has_display():
        raise ValueError("--interactive needs a display (DISPLAY/WAYLAND_DISPLAY is not set); "
                         "write a PNG with -o instead")
    import matplotlib.pyplot as plt
    backend = plt.get_backend().lower()
    if backend in ("agg", "pdf", "ps", "svg", "cairo", "template") or "inline" in backend:
        raise ValueError(f"--interactive needs a GUI matplotlib backend, the current one is {backend!r}")
    fig = plt.figure(figsize=(7, 8))
    state = InteractiveState(fig, spec, dims=dims, n=n, seed=seed, start=start, grid=grid, max_dim=max_dim)
    plt.show()
    return state
