"""Layout of the matplotlib figures: canvas, margins, ticks, limits, legends and titles.

One place for the decisions every figure of :mod:`.plots`, :mod:`.analysis_plots`,
:mod:`.viewer_mpl` and the time-to-error benchmark shares, so that no text is
clipped and no two texts overlap:

* margins come from the text itself: figures use matplotlib's constrained
  layout (the axes shrink until their tick labels, axis labels, titles and
  outside legends fit the canvas), never fixed fractions;
* legends that would cover curves sit outside the axes (:func:`legend_right`, :func:`legend_below`);
* log axes get ticks chosen here (:func:`log_ticks`): decades when two or more
  fall inside the range, else 1-2-5 (or 1..9) times a power of ten with short
  plain labels -- never matplotlib's minor labels "3x10^1 4x10^1" that overlap;
* sample-count axes (spp, n) are base 2 with integer labels 1, 2, 4, ...,
  every second or fourth power when there are many (:func:`base2_axis`);
* y-ranges are fitted to the data and its confidence bands (:func:`log_limits`),
  and reference slopes are drawn only across the part of that range they cross
  (:func:`guide_segment`);
* titles are wrapped to the figure's width (:func:`wrap_title`).

matplotlib is imported inside the functions only (Blender has none).
"""
from __future__ import annotations

import io
import math
import textwrap

import numpy as np

GUIDE = "guide"          # gid of reference lines (slopes, the line at 1): drawn, but not data
LEGEND_FONTSIZE = 7
TITLE_FONTSIZE = 10
MAX_BASE2_LABELS = 9
MAX_LOG_LABELS = 7
BAND_REACH = 3.0         # a confidence band widens a fitted log range by at most this factor
# Average advance of a DejaVu Sans character, in units of the font size (for wrapping).
CHAR_WIDTH_EM = 0.6
LEGEND_LINE_EM = 1.75    # height of a legend row (text and label spacing), in units of the font size


def figure(w=6.4, h=4.6, dpi=100):
    """A Figure on an Agg canvas with constrained layout (margins measured from the text)."""
    from matplotlib.figure import Figure
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    fig = Figure(figsize=(w, h), dpi=dpi, layout="constrained")
    fig.get_layout_engine().set(w_pad=0.04, h_pad=0.04, wspace=0.03, hspace=0.03)
    FigureCanvasAgg(fig)
    return fig


def save(fig, path):
    """Write ``fig`` as PNG to ``path`` atomically; return the path."""
    from .store import atomic_write_bytes
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    atomic_write_bytes(path, buf.getvalue())
    return path


def wrap_title(text, width_in, fontsize=TITLE_FONTSIZE):
    """``text`` wrapped at spaces to lines that fit ``width_in`` inches (an estimate from the
    font's mean character width; the layout test measures the result)."""
    chars = max(20, int(width_in * 72 / (fontsize * CHAR_WIDTH_EM)))
    lines = []
    for part in str(text).split("\n"):
        lines.extend(textwrap.wrap(part, chars, break_long_words=False, break_on_hyphens=False) or [""])
    return "\n".join(lines)


def suptitle(fig, text, fontsize=TITLE_FONTSIZE):
    """A title of ``fig`` (a Figure or SubFigure) wrapped to its width."""
    fig.suptitle(wrap_title(text, 0.96 * fig.bbox.width / fig.figure.dpi, fontsize), fontsize=fontsize)


# ---------------------------------------------------------------------- ticks
def _pow2_label(k):
    return str(2 ** k) if k <= 16 else f"$2^{{{k}}}$"


def base2_axis(ax, which, values):
    """Base-2 log scale on ``ax``'s x or y axis (``which``) for sample counts ``values``:
    major ticks at the powers of 2 spanning the values, labelled 1, 2, 4, ... (every
    second or fourth power when more than MAX_BASE2_LABELS), the other powers as
    unlabelled minor ticks; limits a quarter octave beyond the data."""
    from matplotlib.ticker import FixedLocator, FuncFormatter, NullFormatter
    v = np.asarray([x for x in values if x > 0 and math.isfinite(x)], float)
    if v.size == 0:
        v = np.array([1.0])
    lo, hi = math.floor(math.log2(v.min()) + 1e-9), math.ceil(math.log2(v.max()) - 1e-9)
    step = 1
    while (hi - lo) // step + 1 > MAX_BASE2_LABELS:
        step *= 2
    major = [k for k in range(lo, hi + 1) if (k - lo) % step == 0]
    minor = [k for k in range(lo, hi + 1) if k not in major]
    axis = ax.xaxis if which == "x" else ax.yaxis
    (ax.set_xscale if which == "x" else ax.set_yscale)("log", base=2)
    axis.set_major_locator(FixedLocator([2.0 ** k for k in major]))
    axis.set_minor_locator(FixedLocator([2.0 ** k for k in minor]))
    axis.set_major_formatter(FuncFormatter(lambda x, _pos: _pow2_label(int(round(math.log2(x)))) if x > 0 else ""))
    axis.set_minor_formatter(NullFormatter())
    pad = 2 ** 0.25
    (ax.set_xlim if which == "x" else ax.set_ylim)(v.min() / pad, v.max() * pad)


def _plain(v):
    """A short label of a positive tick value: 0.02, 300, 2e-05 -> "$2\\times10^{-5}$"."""
    e = math.floor(math.log10(v) + 1e-12)
    m = v / 10 ** e
    if -3 <= e <= 4:
        return f"{v:.{max(0, -e + (0 if abs(m - round(m)) < 1e-6 else 1))}f}"
    mant = f"{m:.1f}".rstrip("0").rstrip(".")
    return f"${mant}\\times10^{{{e}}}$"


def _decade(v):
    e = int(round(math.log10(v)))
    return f"$10^{{{e}}}$"


def log_ticks(lo, hi):
    """Major ticks, their labels and unlabelled minor ticks for a log axis over [lo, hi].

    Two or more decades inside: the decades (every k-th when more than
    MAX_LOG_LABELS), minor ticks at 2..9 times them (when thinned: at the decades left
    out).  Fewer: 1, 2, 5 times a power of ten if two of them fall inside, else 1..9
    times one if three do, else four values evenly spaced in log, rounded to two
    digits; plain labels (0.02, 300)."""
    lo, hi = float(lo), float(hi)
    e0, e1 = math.floor(math.log10(lo)), math.ceil(math.log10(hi))
    decades = [10.0 ** e for e in range(e0, e1 + 1) if lo <= 10.0 ** e * (1 + 1e-9) and 10.0 ** e <= hi * (1 + 1e-9)]
    if len(decades) >= 2:
        step = 1
        while (len(decades) - 1) // step + 1 > MAX_LOG_LABELS:
            step += 1
        major = decades[::step]
        if step > 1:                          # the decades left out, unlabelled
            minor = [d for d in decades if d not in major]
        else:
            minor = [m * 10.0 ** e for e in range(e0, e1 + 1) for m in range(2, 10) if lo <= m * 10.0 ** e <= hi]
        return major, [_decade(v) for v in major], minor
    for subs in ((1, 2, 5), (1, 2, 3, 4, 5, 6, 7, 8, 9)):
        ticks = [m * 10.0 ** e for e in range(e0, e1 + 1) for m in subs if lo <= m * 10.0 ** e <= hi]
        if len(ticks) >= 2 + (len(subs) > 3):
            minor = [m * 10.0 ** e for e in range(e0, e1 + 1) for m in range(1, 10)
                     if lo <= m * 10.0 ** e <= hi and not any(abs(m * 10.0 ** e - t) < 1e-12 * t for t in ticks)]
            return ticks, [_plain(v) for v in ticks], minor
    ticks = []
    for t in np.geomspace(lo, hi, 6)[1:-1]:
        e = math.floor(math.log10(t))
        r = round(t / 10 ** (e - 1)) * 10.0 ** (e - 1)
        if not ticks or r > ticks[-1]:
            ticks.append(r)
    return ticks, [_plain(v) for v in ticks], []


def log_axis(ax, which, lo, hi):
    """Log scale on ``ax``'s x or y axis with limits [lo, hi] and :func:`log_ticks`."""
    from matplotlib.ticker import FixedFormatter, FixedLocator, NullFormatter
    axis = ax.xaxis if which == "x" else ax.yaxis
    (ax.set_xscale if which == "x" else ax.set_yscale)("log")
    (ax.set_xlim if which == "x" else ax.set_ylim)(lo, hi)
    major, labels, minor = log_ticks(lo, hi)
    axis.set_major_locator(FixedLocator(major))
    axis.set_major_formatter(FixedFormatter(labels))
    axis.set_minor_locator(FixedLocator(minor))
    axis.set_minor_formatter(NullFormatter())


def _positive(values):
    v = np.ravel(np.asarray(list(values), float))
    return v[np.isfinite(v) & (v > 0)]


def log_limits(values, *, bands=(), reach=BAND_REACH, margin=0.05):
    """(lo, hi) of a log axis fitted to the positive finite ``values`` and their interval
    bounds ``bands``, with ``margin`` of the log span on each side (at least 4 %); a band
    widens the range by at most ``reach`` times beyond the values (an interval reaching
    near 0 would stretch it over decades; its band then runs to the axis' edge).  None
    when there are no values."""
    v = _positive(values)
    if v.size == 0:
        v = _positive(bands)
        if v.size == 0:
            return None
    b = _positive(bands)
    lo, hi = v.min(), v.max()
    if b.size:
        lo = max(min(lo, b.min()), lo / reach)
        hi = min(max(hi, b.max()), hi * reach)
    a, z = math.log10(lo), math.log10(hi)
    pad = max(margin * (z - a), math.log10(1.04))
    return 10 ** (a - pad), 10 ** (z + pad)


def guide_segment(x0, y0, slope, xlim, ylim):
    """End points of the reference line y = y0 (x / x0)^slope over ``xlim``, cut to where it
    lies inside ``ylim`` (None when it never does)."""
    (xa, xb), (ya, yb) = xlim, ylim
    if slope == 0:
        return ([xa, xb], [y0, y0]) if ya <= y0 <= yb else None
    # x where the line meets the bottom and top of the range
    xs = sorted([x0 * (ya / y0) ** (1 / slope), x0 * (yb / y0) ** (1 / slope)])
    a, b = max(xa, xs[0]), min(xb, xs[1])
    if not a < b:
        return None
    return [a, b], [y0 * (a / x0) ** slope, y0 * (b / x0) ** slope]


# ------------------------------------------------------------------- legends
def _legend_columns(labels, width_in, fontsize):
    """How many columns of ``labels`` fit side by side in ``width_in`` inches."""
    longest = max(max((len(line) for line in str(t).split("\n")), default=1) for t in labels)
    column = (longest * CHAR_WIDTH_EM + 4.5) * fontsize / 72          # text, handle and gaps
    return int(max(1, min(len(labels), (0.95 * width_in) // column)))


def _handles(fig):
    """The legend handles and labels of every axes of ``fig``, each label once."""
    handles, labels = [], []
    for ax in fig.axes:
        h, lab = ax.get_legend_handles_labels()
        for hh, ll in zip(h, lab):
            if ll not in labels:
                handles.append(hh)
                labels.append(ll)
    return handles, labels


def legend_right(ax, handles=None, labels=None, *, title=None, fontsize=LEGEND_FONTSIZE):
    """A legend to the right of ``ax``, its top level with the axes' top, so that it covers no
    data; constrained layout narrows the axes (and those sharing its column) to make room.
    Handles default to those of every axes of the figure (each label once)."""
    if handles is None:
        handles, labels = _handles(ax.figure)
    if not handles:
        return None
    # more lines than the figure is tall: side-by-side columns
    lines = sum(str(t).count("\n") + 1 for t in labels) + (title is not None)
    fit = max(1, int(0.85 * ax.figure.get_figheight() * 72 / (LEGEND_LINE_EM * fontsize)))
    return ax.legend(handles, labels, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0,
                     ncols=-(-lines // fit), fontsize=fontsize, title=title, title_fontsize=fontsize,
                     alignment="left", frameon=False)


def legend_below(fig, handles=None, labels=None, *, fontsize=LEGEND_FONTSIZE, ncols=None):
    """A legend of ``fig`` (a Figure or SubFigure) below all its axes, in ``ncols`` columns
    (default: as many as fit its width); constrained layout makes room for it."""
    if handles is None:
        handles, labels = _handles(fig)
    if not handles:
        return None
    width = fig.bbox.width / fig.figure.dpi                      # a SubFigure's share too
    return fig.legend(handles, labels, loc="outside lower center",
                      ncols=ncols or _legend_columns(labels, width, fontsize), fontsize=fontsize, frameon=False)


def colors(n):
    """``n`` distinct line colours in a fixed order (tab10, then tab20)."""
    from matplotlib import colormaps
    base = list(colormaps["tab10"].colors)
    if n > len(base):
        base += [c for c in colormaps["tab20"].colors if c not in base]
    return [base[k % len(base)] for k in range(n)]
