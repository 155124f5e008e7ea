"""Measurements of a drawn matplotlib figure's text boxes, for the figure-layout tests.

Every visible text artist of a figure (titles, axis labels, the tick labels
that are drawn, legend texts, colour-bar labels, free text) is measured with
``get_window_extent`` after ``fig.canvas.draw()``; :func:`layout_problems`
lists the boxes that leave the canvas, the pairs of boxes that overlap, the
legends that overlap a text outside them, and the legends that cover a plotted
data point or a line segment between two of them.  Pure measurement: matplotlib's
own renderer gives the extents, nothing here knows how the figures are built.
"""
from __future__ import annotations

import numpy as np

TOLERANCE_PX = 0.5      # boxes that touch within half a pixel are not counted


def _tick_texts(axis):
    """The tick labels an axis draws (the ticks inside its view interval, visible labels)."""
    if not axis.get_visible():
        return []
    out = []
    for tick in axis._update_ticks():
        for lab in (tick.label1, tick.label2):
            if lab.get_visible() and lab.get_text().strip():
                out.append(lab)
    return out


def _all_tick_labels(fig):
    owned = set()
    for ax in fig.axes:
        for axis in (ax.xaxis, ax.yaxis):
            for tick in axis.majorTicks + axis.minorTicks:
                owned.add(id(tick.label1))
                owned.add(id(tick.label2))
    return owned


def text_boxes(fig):
    """Draw ``fig`` and return [(kind, text, Bbox)] for every visible non-empty text.

    ``kind`` is "tick" for tick labels, "legend" for legend texts and titles,
    "text" for the rest."""
    from matplotlib.text import Text
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    owned = _all_tick_labels(fig)
    legend_texts = {}
    for leg in legends(fig):
        for t in leg.get_texts() + [leg.get_title()]:
            legend_texts[id(t)] = leg
    out = []
    for ax in fig.axes:
        if not ax.get_visible() or not ax.axison:
            continue
        for axis in (ax.xaxis, ax.yaxis):
            for t in _tick_texts(axis):
                out.append(("tick", t.get_text(), t.get_window_extent(renderer)))
    seen = set()
    for t in fig.findobj(Text):
        if id(t) in owned or id(t) in seen:
            continue
        seen.add(id(t))
        if not t.get_visible() or not t.get_text().strip() or not _ancestors_visible(t):
            continue
        if t.axes is not None and not t.axes.get_visible():
            continue
        kind = "legend" if id(t) in legend_texts else "text"
        if id(t) in legend_texts and not legend_texts[id(t)].get_visible():
            continue
        out.append((kind, t.get_text(), t.get_window_extent(renderer)))
    return out


def _ancestors_visible(t):
    # an axis label of an axis turned off, an offset text of a hidden axis
    ax = t.axes
    if ax is None:
        return True
    if not ax.axison and t is not ax.title and t not in (ax._left_title, ax._right_title) \
            and t not in ax.texts:
        return False
    for axis in (ax.xaxis, ax.yaxis):
        if t in (axis.label, axis.offsetText) and not axis.get_visible():
            return False
    return True


def legends(fig):
    """The visible legends of the figure, its subfigures and its axes."""
    from matplotlib.legend import Legend
    return [leg for leg in fig.findobj(Legend) if leg.get_visible()]


def _overlap(a, b, tol=TOLERANCE_PX):
    return (min(a.x1, b.x1) - max(a.x0, b.x0) > tol) and (min(a.y1, b.y1) - max(a.y0, b.y0) > tol)


def _inside_canvas(box, fig, tol=TOLERANCE_PX):
    w, h = fig.canvas.get_width_height()
    return box.x0 >= -tol and box.y0 >= -tol and box.x1 <= w + tol and box.y1 <= h + tol


def data_points(ax):
    """Display coordinates of the plotted data of ``ax``: line vertices (and points
    along each segment, in display space), scatter offsets, error-bar ends.  Lines with
    gid "guide" (reference slopes, the line at 1) are not data."""
    from matplotlib.collections import LineCollection, PathCollection
    from matplotlib.lines import Line2D
    pts = []
    for line in ax.get_lines():
        if not isinstance(line, Line2D) or not line.get_visible() or line.get_gid() == "guide":
            continue
        xy = np.column_stack([np.asarray(line.get_xdata(), float), np.asarray(line.get_ydata(), float)])
        if xy.size == 0:
            continue
        d = ax.transData.transform(xy)
        d = d[np.all(np.isfinite(d), axis=1)]
        if len(d) > 1 and line.get_linestyle() not in ("None", "none", "", " "):
            t = np.linspace(0, 1, 24)[:, None, None]
            d = np.concatenate([d, (d[:-1] + t * (d[1:] - d[:-1])).reshape(-1, 2)])
        pts.append(d)
    for coll in ax.collections:
        if not coll.get_visible() or coll.get_gid() == "guide":
            continue
        if isinstance(coll, PathCollection) and len(coll.get_offsets()):
            d = coll.get_offset_transform().transform(np.asarray(coll.get_offsets(), float))
            pts.append(d[np.all(np.isfinite(d), axis=1)])
        elif isinstance(coll, LineCollection):
            for seg in coll.get_segments():
                d = coll.get_transform().transform(np.asarray(seg, float))
                pts.append(d[np.all(np.isfinite(d), axis=1)])
    if not pts:
        return np.zeros((0, 2))
    p = np.concatenate(pts)
    box = ax.get_window_extent()
    keep = (p[:, 0] >= box.x0) & (p[:, 0] <= box.x1) & (p[:, 1] >= box.y0) & (p[:, 1] <= box.y1)
    return p[keep]


def layout_problems(fig):
    """Everything wrong with the text layout of ``fig``, as readable strings (empty: none)."""
    boxes = text_boxes(fig)
    renderer = fig.canvas.get_renderer()
    problems = []
    w, h = fig.canvas.get_width_height()
    for kind, text, box in boxes:
        if not _inside_canvas(box, fig):
            problems.append(f"{kind} {text!r} leaves the {w}x{h} canvas: {_fmt(box)}")
    for i in range(len(boxes)):
        for j in range(i + 1, len(boxes)):
            if _overlap(boxes[i][2], boxes[j][2]):
                problems.append(f"{boxes[i][0]} {boxes[i][1]!r} {_fmt(boxes[i][2])} overlaps "
                                f"{boxes[j][0]} {boxes[j][1]!r} {_fmt(boxes[j][2])}")
    frames = [leg.get_window_extent(renderer) for leg in legends(fig)]
    for i in range(len(frames)):
        for j in range(i + 1, len(frames)):
            if _overlap(frames[i], frames[j]):
                problems.append(f"legend {_fmt(frames[i])} overlaps legend {_fmt(frames[j])}")
    for leg in legends(fig):
        frame = leg.get_window_extent(renderer)
        if not _inside_canvas(frame, fig):
            problems.append(f"legend {_fmt(frame)} leaves the {w}x{h} canvas")
        mine = {t.get_text() for t in leg.get_texts()} | {leg.get_title().get_text()}
        for kind, text, box in boxes:
            if kind != "legend" and _overlap(frame, box) and text not in mine:
                problems.append(f"legend {_fmt(frame)} overlaps {kind} {text!r} {_fmt(box)}")
        for ax in fig.axes:
            if not _overlap(frame, ax.get_window_extent(renderer)):
                continue
            p = data_points(ax)
            inside = (p[:, 0] > frame.x0) & (p[:, 0] < frame.x1) & (p[:, 1] > frame.y0) & (p[:, 1] < frame.y1)
            if inside.any():
                problems.append(f"legend {_fmt(frame)} covers {int(inside.sum())} data point(s) of an axes")
    return problems


def _fmt(b):
    return f"[{b.x0:.1f}, {b.y0:.1f}, {b.x1:.1f}, {b.y1:.1f}]"
