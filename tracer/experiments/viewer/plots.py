"""Matplotlib figures of the convergence study and the integrand test bed (PNG).

matplotlib is imported lazily here, never at package import (it is not
available inside Blender; the add-on uses :mod:`tracer.experiments.viewer.raster`
instead).  Figures are built with the object-oriented API on an Agg canvas, so
no pyplot backend is touched; the layout rules (constrained layout, legends
outside the axes, base-2 sample-count axes, y-ranges fitted to the data) are
those of :mod:`.figure_layout`.

Each figure has a builder that returns the Figure (``error_figure``,
``efficiency_figure``, ``koksma_hlawka_figure``, ``crop_grid_figure``, and
``study_figures`` / ``integrate_figures`` for a whole run) and a writer that
saves it (``study_plots``, ``integrate_plots``, ...), so the figures a command
writes can be measured before they are saved.

Summary fields read (``summary.json`` of a study or an integrate run):
``run["samplers"]`` (the plotting order), ``run["baseline"]``, the title's
settings (study: ``scene``, ``resolution``, ``render`` {``integrator``,
``outline_samples``}, ``seeds``; integrate: ``integrand``, ``dims``,
``randomizations``), and per sampler ``per_spp`` / ``per_n`` rows with
``rmse``, ``rmse_ci``, ``seconds``, ``efficiency``, ``efficiency_ci``,
``mse_ratio``, ``mse_ratio_ci``, ``efficiency_ratio``, ``efficiency_ratio_ci``,
plus ``slope``, ``slope_ci`` and ``fit_warning``.  Fields a summary lacks are
left out of the figures (no ratio panel without ``baseline`` and ratios, no
band without intervals).
"""
from __future__ import annotations

import math
import os

import numpy as np

from ...base.labels import is_sampler_label, sampler_label
from ..common import figure_layout as fl

GUIDE_SLOPES = (-0.5, -1.0, -1.5)
GUIDE_STYLES = {-0.5: ":", -1.0: "--", -1.5: "-."}
ERROR_SIZE = (8.6, 4.8)              # inches: one panel (legend to the right)
ERROR_RATIO_SIZE = (8.6, 6.8)        # with the ratio-to-baseline panel under it
RATIO_HEIGHTS = (3.0, 1.5)
DODGE_OCTAVES = 0.05                 # horizontal offset between samplers' error bars in the ratio panel


def _figure(w=6.4, h=4.6):
    """A Figure with constrained layout (:func:`.figure_layout.figure`)."""
    return fl.figure(w, h)


def _save(fig, path):
    """Write ``fig`` to ``path`` (:func:`.figure_layout.save`, the one writer of every figure)."""
    return fl.save(fig, path)


# ------------------------------------------------------------------- summary
def _entries(summary):
    """(label, entry) of the samplers, in the run's order (``run["samplers"]``), then any others."""
    found = {k: v for k, v in summary.items() if isinstance(v, dict) and is_sampler_label(k)}
    order = [k for k in ((summary.get("run") or {}).get("samplers") or []) if k in found]
    order += [k for k in found if k not in order]
    return [(k, found[k]) for k in order]


def _peer_entries(summary):
    """The peer renderers' curves of a study (``summary["peers"]``, e.g. Cycles for
    ``--reference cycles``): (label, entry) with the renderer named."""
    peers = summary.get("peers") or {}
    return [(f"{k.split(':')[0].capitalize()} ({k.split(':', 1)[1] or 'default'}), same run", v)
            for k, v in peers.items() if isinstance(v, dict)]


def _column(per, key):
    return np.array([float(p[key]) if p.get(key) is not None else np.nan for p in per], float)


def _interval(per, key):
    """(lo, hi) arrays of ``key``'s interval (NaN where absent)."""
    lo = np.array([float(p[key][0]) if p.get(key) else np.nan for p in per], float)
    hi = np.array([float(p[key][1]) if p.get(key) else np.nan for p in per], float)
    return lo, hi


def _has_ratios(summary, xcol, key):
    if not (summary.get("run") or {}).get("baseline"):
        return False
    return any(p.get(key) is not None for _, e in _entries(summary) for p in e.get("per_" + xcol, []))


def _level(summary, entries):
    lv = [e.get("level") for _, e in entries if e.get("level")] or [(summary.get("run") or {}).get("level")]
    return lv[0] or 0.95


def _slope_text(label, e):
    slope, ci = e.get("slope"), e.get("slope_ci")
    text = label
    if slope is not None and ci:
        text = f"{label}  {slope:+.2f} [{ci[0]:+.2f}, {ci[1]:+.2f}]"
    if e.get("fit_warning"):
        text += f"\n    ({e['fit_warning']})"
    return text


def _outline_text(outline):
    if outline is None:
        return None
    values = outline if isinstance(outline, (list, tuple)) else [outline]
    words = ["off" if int(v) <= 1 else str(int(v)) for v in values]
    return "outline " + " / ".join(words)


def study_context(run):
    """The study's settings for a title: scene, resolution, integrator, outline setting, seeds."""
    render = run.get("render") or {}
    res = run.get("resolution")
    parts = [run.get("scene"),
             f"{res[0]}×{res[1]} px" if res else None,
             render.get("integrator", run.get("integrator")),
             _outline_text(render.get("outline_samples", run.get("outline_samples"))),
             f"{run['seeds']} seeds" if run.get("seeds") else None]
    return ", ".join(str(p) for p in parts if p)


def integrate_context(run):
    """The integrate run's settings for a title: integrand, dimension, randomizations."""
    return f"{run['integrand']}, s = {run['dims']}, R = {run['randomizations']}"


# ---------------------------------------------------------------- the panels
def _colour_of(entries):
    return dict(zip([k for k, _ in entries], fl.colors(len(entries))))


def _band(x, lo, hi, ok):
    """A CI band's (x, lo, hi) where the curve is drawn and the interval known, or None;
    lo <= 0 (an interval reaching 0) and hi = inf stay, :func:`_fill_bands` draws them at
    the axis' edge."""
    keep = ok & np.isfinite(lo) & ~np.isnan(hi)
    if keep.sum() < 2:
        return None
    return x[keep], lo[keep], hi[keep]


def _band_values(band):
    """The band's finite positive bounds (for the axis limits)."""
    if band is None:
        return []
    v = np.concatenate([band[1], band[2]])
    return v[np.isfinite(v) & (v > 0)].tolist()


def _fill_bands(ax, bands, ylim):
    """Fill each (x, lo, hi, colour) band, bounds beyond ``ylim`` (e.g. <= 0, inf) at the axis' edge."""
    for x, lo, hi, colour in bands:
        ax.fill_between(x, np.clip(lo, *ylim), np.clip(hi, *ylim), color=colour, alpha=0.18, lw=0)


def _draw_error_curves(ax, summary, xcol, use_seconds):
    """RMSE curves; returns (plotted x values, y values, their CI bounds, first points of the
    samplers, the bands to fill once the limits are known)."""
    entries = _entries(summary)
    colour = _colour_of(entries)
    peers = _peer_entries(summary)
    xs, ys, bounds, firsts, bands = [], [], [], [], []
    for label, e in entries + peers:
        per = e.get("per_" + xcol, [])
        if not per:
            continue
        peer = label not in colour
        x = _column(per, "seconds" if use_seconds else xcol)
        y = _column(per, "rmse")
        lo, hi = _interval(per, "rmse_ci")
        ok = (x > 0) & (y > 0) & np.isfinite(x) & np.isfinite(y)
        if not ok.any():
            continue
        text = label if use_seconds else _slope_text(label, e)
        style = dict(color="k", ls="--", marker="s") if peer else dict(color=colour[label], marker="o")
        ax.plot(x[ok], y[ok], ms=3, lw=1.3, label=text, **style)
        band = _band(x, lo, hi, ok)
        if band is not None:
            bands.append((*band, style["color"]))
        bounds.extend(_band_values(band))
        xs.extend(x[ok].tolist())
        ys.extend(y[ok].tolist())
        if not peer:
            firsts.append((x[ok][0], y[ok][0]))
    return xs, ys, bounds, firsts, bands


def _draw_guides(ax, firsts, xlim, ylim):
    """Reference slopes -1/2, -1, -3/2 through the samplers' first points, cut to the axes' range."""
    if not firsts:
        return
    x0 = min(f[0] for f in firsts)
    y0 = math.exp(np.mean([math.log(f[1]) for f in firsts if f[0] == x0]))
    for s in GUIDE_SLOPES:
        seg = fl.guide_segment(x0, y0, s, xlim, ylim)
        if seg is not None:
            ax.plot(seg[0], seg[1], color="0.45", lw=0.9, ls=GUIDE_STYLES.get(s, ":"), label=f"slope {s:g}",
                    gid=fl.GUIDE)


def _draw_ratio_panel(ax, summary, xcol, key, ylabel):
    """Per sampler (not the baseline) ``key`` = value / baseline value with its CI as error bars,
    samplers dodged sideways; the line at 1; log y."""
    entries = _entries(summary)
    colour = _colour_of(entries)
    baseline = summary["run"]["baseline"]
    others = [(k, e) for k, e in entries if k != baseline]
    ys, bounds = [1.0], []
    drawn = []
    for i, (label, e) in enumerate(others):
        per = e.get("per_" + xcol, [])
        x = _column(per, xcol)
        y = _column(per, key)
        lo, hi = _interval(per, key + "_ci")
        ok = (x > 0) & (y > 0) & np.isfinite(y)
        if not ok.any():
            continue
        dodge = 2.0 ** (DODGE_OCTAVES * (i - (len(others) - 1) / 2))
        drawn.append((x[ok] * dodge, y[ok], lo[ok], hi[ok], colour[label]))
        ys.extend(y[ok].tolist())
        bounds.extend(np.concatenate([lo[ok], hi[ok]]).tolist())
    ax.axhline(1.0, color="0.3", lw=0.9, ls="--", label=f"baseline: {baseline}", gid=fl.GUIDE)
    lim = fl.log_limits(ys, bands=bounds)
    for x, y, lo, hi, c in drawn:
        low = np.where(np.isfinite(lo), np.clip(lo, *lim), y)          # bounds beyond the axis at its edge
        high = np.where(np.isnan(hi), y, np.clip(hi, *lim))
        ax.errorbar(x, y, yerr=[np.maximum(y - low, 0), np.maximum(high - y, 0)], fmt="o", ms=3, lw=1, capsize=2,
                    color=c, label="_nolegend_")
    fl.log_axis(ax, "y", *lim)
    ax.set_ylabel(ylabel)
    ax.grid(True, which="major", alpha=0.25)
    return bool(drawn)


def _panels(summary, xcol, ratio_key):
    """A figure with one axes, or two sharing x (the ratio panel under it) when the summary
    has ``ratio_key`` (None: never); returns (fig, ax, ratio_ax or None)."""
    if ratio_key is not None and _has_ratios(summary, xcol, ratio_key):
        fig = fl.figure(*ERROR_RATIO_SIZE)
        ax, rax = fig.subplots(2, 1, sharex=True, height_ratios=RATIO_HEIGHTS)
        return fig, ax, rax
    fig = fl.figure(*ERROR_SIZE)
    return fig, fig.add_subplot(1, 1, 1), None


# ------------------------------------------------------------------- figures
def error_figure(summary, *, xcol, xlabel, title, use_seconds=False):
    """Log-log RMSE vs ``xcol`` (base 2) or vs seconds, CI bands, reference slopes cut to the
    data's range, each sampler's fitted slope and CI in the legend (outside, right); peer
    renderers (``summary["peers"]``) as black dashed curves.  Against ``xcol`` with ratios in
    the summary: a panel under it with MSE / baseline MSE per sampler (CI error bars)."""
    fig, ax, rax = _panels(summary, xcol, None if use_seconds else "mse_ratio")
    xs, ys, bounds, firsts, bands = _draw_error_curves(ax, summary, xcol, use_seconds)
    ylim = fl.log_limits(ys, bands=bounds)
    if ylim is not None:
        _fill_bands(ax, bands, ylim)
        if use_seconds:
            fl.log_axis(ax, "x", *fl.log_limits(xs, margin=0.04))
        else:
            fl.base2_axis(ax, "x", xs)
            _draw_guides(ax, firsts, ax.get_xlim(), ylim)
        fl.log_axis(ax, "y", *ylim)
    ax.set_ylabel("RMSE")
    ax.grid(True, which="major", alpha=0.25)
    bottom = ax
    if rax is not None:
        _draw_ratio_panel(rax, summary, xcol, "mse_ratio", "MSE / baseline MSE")
        bottom = rax
    bottom.set_xlabel("seconds" if use_seconds else xlabel)
    entries = _entries(summary)
    fl.legend_right(ax, title=None if use_seconds else
                    f"sampler, fitted slope [{100 * _level(summary, entries):.0f} % CI]")
    fl.suptitle(fig, title)
    return fig


def efficiency_figure(summary, *, xcol, title, xlabel=None):
    """Efficiency 1/(MSE · seconds) vs ``xcol`` (base 2) per sampler with its CI band; with
    ratios in the summary a panel under it with efficiency / baseline efficiency."""
    fig, ax, rax = _panels(summary, xcol, "efficiency_ratio")
    entries = _entries(summary)
    colour = _colour_of(entries)
    xs, ys, bounds, bands = [], [], [], []
    for label, e in entries:
        per = e.get("per_" + xcol, [])
        x = _column(per, xcol)
        y = _column(per, "efficiency")
        lo, hi = _interval(per, "efficiency_ci")
        ok = np.isfinite(y) & (y > 0) & (x > 0)
        if not ok.any():
            continue
        ax.plot(x[ok], y[ok], marker="s", ms=3, lw=1.2, label=label, color=colour[label])
        band = _band(x, lo, hi, ok)
        if band is not None:
            bands.append((*band, colour[label]))
        bounds.extend(_band_values(band))
        xs.extend(x[ok].tolist())
        ys.extend(y[ok].tolist())
    if xs:
        ylim = fl.log_limits(ys, bands=bounds)
        _fill_bands(ax, bands, ylim)
        fl.base2_axis(ax, "x", xs)
        fl.log_axis(ax, "y", *ylim)
    ax.set_ylabel("efficiency 1 / (MSE · seconds)")
    ax.grid(True, which="major", alpha=0.25)
    bottom = ax
    if rax is not None:
        _draw_ratio_panel(rax, summary, xcol, "efficiency_ratio", "efficiency / baseline")
        bottom = rax
    bottom.set_xlabel(xlabel or xcol)
    fl.legend_right(ax)
    fl.suptitle(fig, title)
    return fig


def koksma_hlawka_figure(rows, *, title):
    """Measured |error| against the Koksma--Hlawka bound V_HK * D*, with the line y = x
    (the region above it, where the bound would fail, shaded)."""
    fig = fl.figure(7.6, 5.0)
    ax = fig.add_subplot(1, 1, 1)
    groups = {}
    for r in rows:
        groups.setdefault(sampler_label(r["sampler"], r["randomize"], r.get("options", "")), []).append(r)
    vals = []
    for (label, rs), c in zip(groups.items(), fl.colors(len(groups))):
        b = np.array([float(r["bound"]) for r in rs])
        e = np.maximum(np.array([float(r["abs_error"]) for r in rs]), 1e-18)
        ax.scatter(b, e, s=12, label=label, alpha=0.8, color=c)
        vals.extend(b.tolist() + e.tolist())
    lim = fl.log_limits(vals)
    if lim is not None:
        t = np.array(lim)
        ax.plot(t, t, color="k", lw=1, label="|error| = V_HK · D*", gid=fl.GUIDE)
        ax.fill_between(t, t, t[-1] * 10, color="red", alpha=0.06, lw=0, gid=fl.GUIDE)
        fl.log_axis(ax, "x", *lim)
        fl.log_axis(ax, "y", *lim)
    ax.set_xlabel("V_HK(f) · D*(points)   (Koksma–Hlawka bound)")
    ax.set_ylabel("measured |error|")
    ax.grid(True, which="major", alpha=0.25)
    fl.legend_right(ax)
    fl.suptitle(fig, title)
    return fig


def tonemap(image):
    """Linear RGB -> sRGB-encoded uint8 (clip at 1), for previews."""
    x = np.clip(np.nan_to_num(np.asarray(image, np.float64), nan=0.0), 0.0, 1.0)
    srgb = np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1 / 2.4) - 0.055)
    return (srgb * 255 + 0.5).astype(np.uint8)


def crop_grid_figure(crops, *, title):
    """Grid of the same image crop, one panel per sampler: ``crops`` = [(label, image)]."""
    k = len(crops)
    cols = min(k, 4)
    rows = int(math.ceil(k / cols))
    fig = fl.figure(2.6 * cols, 2.8 * rows + 0.4)
    for i, (label, img) in enumerate(crops):
        ax = fig.add_subplot(rows, cols, i + 1)
        ax.imshow(tonemap(img), interpolation="nearest")
        ax.set_title(fl.wrap_title(label, 2.4, 8), fontsize=8)
        ax.set_xticks([])
        ax.set_yticks([])
    fl.suptitle(fig, title)
    return fig


# -------------------------------------------------------------- whole runs
def study_figures(summary):
    """{file name: Figure} of a study's curves: error_vs_spp, error_vs_seconds, efficiency."""
    what = study_context(summary["run"])
    return {"error_vs_spp.png": error_figure(summary, xcol="spp", xlabel="samples per pixel",
                                             title=f"RMSE vs spp — {what}"),
            "error_vs_seconds.png": error_figure(summary, xcol="spp", xlabel="spp",
                                                 title=f"RMSE vs render seconds — {what}", use_seconds=True),
            "efficiency.png": efficiency_figure(summary, xcol="spp", xlabel="samples per pixel",
                                                title=f"efficiency — {what}")}


def integrate_figures(summary, *, kh_rows=None):
    """{file name: Figure} of an integrate run: error_vs_n, error_vs_seconds, efficiency and,
    with ``kh_rows``, koksma_hlawka."""
    run = summary["run"]
    what = integrate_context(run)
    out = {"error_vs_n.png": error_figure(summary, xcol="n", xlabel="n (points)", title=f"RMSE vs n — {what}"),
           "error_vs_seconds.png": error_figure(summary, xcol="n", xlabel="n", title=f"RMSE vs seconds — {what}",
                                                use_seconds=True),
           "efficiency.png": efficiency_figure(summary, xcol="n", xlabel="n (points)", title=f"efficiency — {what}")}
    if kh_rows:
        out["koksma_hlawka.png"] = koksma_hlawka_figure(
            kh_rows, title=f"Koksma–Hlawka: {run['integrand']} (V_HK = {run['variation_hk']:.4g})")
    return out


def _save_all(figures, outdir):
    return [os.path.basename(_save(fig, os.path.join(outdir, name))) for name, fig in figures.items()]


def study_plots(summary, outdir):
    """Write the study's figures (:func:`study_figures`) into ``outdir``; return the file names."""
    return _save_all(study_figures(summary), outdir)


def integrate_plots(summary, outdir, *, kh_rows=None):
    """Write the integrate run's figures (:func:`integrate_figures`); return the file names."""
    return _save_all(integrate_figures(summary, kh_rows=kh_rows), outdir)


def error_plot(summary, path, **kw):
    """Write :func:`error_figure` to ``path``."""
    return _save(error_figure(summary, **kw), path)


def efficiency_plot(summary, path, **kw):
    """Write :func:`efficiency_figure` to ``path``."""
    return _save(efficiency_figure(summary, **kw), path)


def koksma_hlawka_plot(rows, path, *, title):
    """Write :func:`koksma_hlawka_figure` to ``path``."""
    return _save(koksma_hlawka_figure(rows, title=title), path)


def crop_grid_plot(crops, path, *, title):
    """Write :func:`crop_grid_figure` to ``path``."""
    return _save(crop_grid_figure(crops, title=title), path)
