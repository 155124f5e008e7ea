"""Matplotlib plots of the experiments (PNG).  matplotlib is imported lazily here,
never at package import (it is not available inside Blender; the add-on uses
:mod:`tracer.experiments.raster` instead).  Figures are built with the
object-oriented API on an Agg canvas, so no pyplot backend is touched.
"""
from __future__ import annotations

import math
import os

import numpy as np

from ..labels import is_sampler_label, sampler_label

def _figure(w=6.4, h=4.6):
    from matplotlib.figure import Figure
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    fig = Figure(figsize=(w, h), dpi=100)
    FigureCanvasAgg(fig)
    fig.subplots_adjust(left=0.12, right=0.97, bottom=0.11, top=0.92)   # fixed margins: tight_layout is slow
    return fig


def _save(fig, path):
    from .store import atomic_write_bytes
    import io
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    atomic_write_bytes(path, buf.getvalue())
    return path


def _entries(summary):
    return [(k, v) for k, v in summary.items() if isinstance(v, dict) and is_sampler_label(k)]


def _reference_lines(ax, x0, y0, xs, slopes=(-0.5, -1.0, -1.5)):
    xs = np.array([min(xs), max(xs)], float)
    styles = {-0.5: ":", -1.0: "--", -1.5: "-."}
    for s in slopes:
        ax.plot(xs, y0 * (xs / x0) ** s, color="0.45", lw=0.9, ls=styles.get(s, ":"), label=f"slope {s:g}")


def _peer_entries(summary):
    """The peer renderers' curves of a study (``summary["peers"]``, e.g. Cycles for
    ``--reference cycles``): (label, entry) with the renderer named."""
    peers = summary.get("peers") or {}
    return [(f"{k.split(':')[0].capitalize()} ({k.split(':', 1)[1] or 'default'}), same run", v)
            for k, v in peers.items() if isinstance(v, dict)]


def error_plot(summary, path, *, xcol, xlabel, title, use_seconds=False):
    """Log-log RMSE vs ``xcol`` (or vs seconds) with CI bands and reference slopes; peer
    renderers (``summary["peers"]``) as black dashed curves."""
    fig = _figure()
    ax = fig.add_subplot(1, 1, 1)
    firsts, all_x = [], []
    peer_labels = set()
    entries = _entries(summary)
    for label, e in _peer_entries(summary):
        peer_labels.add(label)
        entries.append((label, e))
    for label, e in entries:
        per = e.get("per_" + xcol, [])
        if not per:
            continue
        x = np.array([p["seconds"] if use_seconds else p[xcol] for p in per], float)
        y = np.array([p["rmse"] for p in per], float)
        lo = np.array([p["rmse_ci"][0] for p in per], float)
        hi = np.array([p["rmse_ci"][1] for p in per], float)
        ok = (x > 0) & (y > 0)
        if not ok.any():
            continue
        slope = e.get("slope")
        ci = e.get("slope_ci")
        text = label if slope is None or use_seconds else f"{label}  {slope:+.2f} [{ci[0]:+.2f}, {ci[1]:+.2f}]"
        style = dict(color="k", ls="--", marker="s") if label in peer_labels else dict(marker="o")
        line, = ax.plot(x[ok], y[ok], ms=3, lw=1.3, label=text, **style)
        band = ok & (lo > 0)
        if band.sum() > 1:
            ax.fill_between(x[band], lo[band], hi[band], color=line.get_color(), alpha=0.18, lw=0)
        if label not in peer_labels:
            firsts.append((x[ok][0], y[ok][0]))
        all_x.extend(x[ok].tolist())
    if firsts and not use_seconds:
        x0 = min(f[0] for f in firsts)
        y0 = math.exp(np.mean([math.log(f[1]) for f in firsts if f[0] == x0]))
        _reference_lines(ax, x0, y0, all_x)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("seconds" if use_seconds else xlabel)
    ax.set_ylabel("RMSE")
    ax.set_title(title, fontsize=10)
    ax.grid(True, which="both", alpha=0.25)
    if all_x:
        ax.legend(fontsize=7, loc="best")
    return _save(fig, path)


def efficiency_plot(summary, path, *, xcol, title):
    """Efficiency 1/(MSE * seconds) vs ``xcol`` per sampler (log-log)."""
    fig = _figure()
    ax = fig.add_subplot(1, 1, 1)
    drawn = False
    for label, e in _entries(summary):
        per = e.get("per_" + xcol, [])
        x = np.array([p[xcol] for p in per], float)
        y = np.array([p["efficiency"] for p in per], float)
        ok = np.isfinite(y) & (y > 0)
        if ok.any():
            ax.plot(x[ok], y[ok], marker="s", ms=3, lw=1.2, label=label)
            drawn = True
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(xcol)
    ax.set_ylabel("efficiency 1 / (MSE · seconds)")
    ax.set_title(title, fontsize=10)
    ax.grid(True, which="both", alpha=0.25)
    if drawn:
        ax.legend(fontsize=7)
    return _save(fig, path)


def koksma_hlawka_plot(rows, path, *, title):
    """Measured |error| against the Koksma--Hlawka bound V_HK * D*, with the line y = x."""
    fig = _figure(5.4, 5.0)
    ax = fig.add_subplot(1, 1, 1)
    groups = {}
    for r in rows:
        groups.setdefault(sampler_label(r["sampler"], r["randomize"], r.get("options", "")), []).append(r)
    lo, hi = np.inf, 0.0
    for label, rs in groups.items():
        b = np.array([float(r["bound"]) for r in rs])
        e = np.maximum(np.array([float(r["abs_error"]) for r in rs]), 1e-18)
        ax.scatter(b, e, s=12, label=label, alpha=0.8)
        lo, hi = min(lo, b.min(), e.min()), max(hi, b.max(), e.max())
    if hi > 0:
        t = np.array([max(lo, 1e-18), hi])
        ax.plot(t, t, color="k", lw=1, label="|error| = V_HK · D*")
        ax.fill_between(t, t, t[-1] * 10, color="red", alpha=0.06, lw=0)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("V_HK(f) · D*(points)   (Koksma–Hlawka bound)")
    ax.set_ylabel("measured |error|")
    ax.set_title(title, fontsize=10)
    ax.grid(True, which="both", alpha=0.25)
    ax.legend(fontsize=7)
    return _save(fig, path)


def integrate_plots(summary, outdir, *, kh_rows=None):
    run = summary["run"]
    what = f"{run['integrand']}, s = {run['dims']}, R = {run['randomizations']}"
    out = [error_plot(summary, os.path.join(outdir, "error_vs_n.png"), xcol="n", xlabel="n (points)",
                      title=f"RMSE vs n — {what}"),
           error_plot(summary, os.path.join(outdir, "error_vs_seconds.png"), xcol="n", xlabel="n",
                      title=f"RMSE vs seconds — {what}", use_seconds=True),
           efficiency_plot(summary, os.path.join(outdir, "efficiency.png"), xcol="n", title=f"efficiency — {what}")]
    if kh_rows:
        out.append(koksma_hlawka_plot(kh_rows, os.path.join(outdir, "koksma_hlawka.png"),
                                      title=f"Koksma–Hlawka: {run['integrand']} (V_HK = {run['variation_hk']:.4g})"))
    return [os.path.basename(p) for p in out]


def tonemap(image):
    """Linear RGB -> sRGB-encoded uint8 (clip at 1), for previews."""
    x = np.clip(np.nan_to_num(np.asarray(image, np.float64), nan=0.0), 0.0, 1.0)
    srgb = np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1 / 2.4) - 0.055)
    return (srgb * 255 + 0.5).astype(np.uint8)


def crop_grid_plot(crops, path, *, title):
    """Grid of the same image crop, one panel per sampler: ``crops`` = [(label, image)]."""
    k = len(crops)
    cols = min(k, 4)
    rows = int(math.ceil(k / cols))
    fig = _figure(2.6 * cols, 2.8 * rows + 0.3)
    for i, (label, img) in enumerate(crops):
        ax = fig.add_subplot(rows, cols, i + 1)
        ax.imshow(tonemap(img), interpolation="nearest")
        ax.set_title(label, fontsize=8)
        ax.set_xticks([])
        ax.set_yticks([])
    fig.suptitle(title, fontsize=10)
    fig.subplots_adjust(left=0.02, right=0.98, bottom=0.02, top=0.86 if rows == 1 else 0.92, wspace=0.08,
                        hspace=0.2)
    return _save(fig, path)


def study_plots(summary, outdir):
    run = summary["run"]
    what = f"R = {run['seeds']} seeds, {run['integrator']}"
    out = [error_plot(summary, os.path.join(outdir, "error_vs_spp.png"), xcol="spp", xlabel="samples per pixel",
                      title=f"RMSE vs spp — {what}"),
           error_plot(summary, os.path.join(outdir, "error_vs_seconds.png"), xcol="spp", xlabel="spp",
                      title=f"RMSE vs render seconds — {what}", use_seconds=True),
           efficiency_plot(summary, os.path.join(outdir, "efficiency.png"), xcol="spp", title=f"efficiency — {what}")]
    return [os.path.basename(p) for p in out]
