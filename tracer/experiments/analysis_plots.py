"""Plots of the analysis tools (spectra, error estimates, dimensions); matplotlib
imported lazily through :mod:`tracer.experiments.plots`."""
from __future__ import annotations

import math

import numpy as np

from .plots import _figure, _save


def spectrum_plot(result, path):
    """Three panels: the 2-D power spectrum (log scale, DC hidden), the radial
    power with the white-noise line 1, the anisotropy with its white-noise background."""
    fig = _figure(13.5, 4.4)
    fig.subplots_adjust(left=0.05, right=0.98, bottom=0.13, top=0.86, wspace=0.42)
    k = result.kmax
    p = np.array(result.power, dtype=np.float64)
    p[k, k] = np.nan
    ax = fig.add_subplot(1, 3, 1)
    with np.errstate(divide="ignore"):
        img = np.log10(np.maximum(p, 1e-6)).T
    im = ax.imshow(img, origin="lower", extent=(-k - 0.5, k + 0.5, -k - 0.5, k + 0.5), cmap="magma",
                   vmin=-2, vmax=max(1.0, float(np.nanmax(img))))
    fig.colorbar(im, ax=ax, fraction=0.046, pad=0.04, label="log10 P(k)")
    ax.set_xlabel("k_x")
    ax.set_ylabel("k_y")
    ax.set_title("power spectrum")
    rad = result.radial
    root = math.sqrt(max(result.n, 1))
    f = rad["frequency"] / root
    ax = fig.add_subplot(1, 3, 2)
    ax.plot(f, rad["power"], lw=1.2, label="radial power")
    ax.axhline(1.0, color="0.4", ls="--", lw=1, label="independent random points")
    ax.set_xlabel("frequency |k| / sqrt(n)")
    ax.set_ylabel("P_r")
    ax.set_ylim(0, max(2.0, float(np.nanmax(rad["power"][:len(f)])) * 1.05 if len(f) else 2.0))
    ax.legend(fontsize=8)
    ax.set_title("radially averaged power")
    ax = fig.add_subplot(1, 3, 3)
    ax.plot(f, rad["anisotropy_db"], lw=1.0)
    ax.axhline(result.white_anisotropy_db, color="0.4", ls="--", lw=1,
               label=f"white noise, R={result.realizations}")
    ax.set_xlabel("frequency |k| / sqrt(n)")
    ax.set_ylabel("anisotropy (dB)")
    ax.legend(fontsize=8)
    ax.set_title("anisotropy")
    fig.suptitle(result.title, fontsize=10)
    return _save(fig, path)


def _short_minor_log_labels(axis):
    # Within less than a decade matplotlib labels the minor ticks as "3 x 10^-1", which
    # overlap; plain numbers ("0.3") fit (labels still appear only for short ranges).
    from matplotlib.ticker import LogFormatter
    axis.set_minor_formatter(LogFormatter(labelOnlyBase=False, minor_thresholds=(2, 0.4)))


def error_spectra_plot(entries, path, *, title):
    """Radial power of error images, one line per sampler, normalised by each
    sampler's mean error power (white noise: a flat line at 1).

    ``entries``: list of (label, frequency in cycles/pixel, normalised radial power)."""
    fig = _figure(6.4, 4.6)
    ax = fig.add_subplot(1, 1, 1)
    for label, f, p in entries:
        ax.plot(f, p, lw=1.2, label=label)
    ax.axhline(1.0, color="0.4", ls="--", lw=1, label="white noise")
    ax.set_xlabel("frequency (cycles per pixel)")
    ax.set_ylabel("radial error power / mean")
    ax.set_yscale("log")
    _short_minor_log_labels(ax.yaxis)
    fig.subplots_adjust(left=0.16)          # room for the log axis' label
    ax.legend(fontsize=8)
    ax.set_title(title, fontsize=10)
    return _save(fig, path)


def calibration_plot(points, path, *, title):
    """Estimated vs true MSE (log-log); ``points``: list of (label, marker, true, estimated)."""
    fig = _figure(6.4, 5.2)
    ax = fig.add_subplot(1, 1, 1)
    lo, hi = math.inf, 0.0
    for label, marker, true, est in points:
        t, e = np.asarray(true, float), np.asarray(est, float)
        ok = (t > 0) & (e > 0) & np.isfinite(t) & np.isfinite(e)
        if not ok.any():
            continue
        ax.scatter(t[ok], e[ok], marker=marker, s=22, label=label)
        lo, hi = min(lo, t[ok].min(), e[ok].min()), max(hi, t[ok].max(), e[ok].max())
    if hi > 0:
        ax.plot([lo, hi], [lo, hi], color="0.4", ls="--", lw=1, label="estimate = truth")
        ax.set_xscale("log")
        ax.set_yscale("log")
        _short_minor_log_labels(ax.xaxis)
        _short_minor_log_labels(ax.yaxis)
    fig.subplots_adjust(left=0.16)
    ax.set_xlabel("true MSE (vs reference)")
    ax.set_ylabel("estimated MSE")
    ax.legend(fontsize=7)
    ax.set_title(title, fontsize=10)
    return _save(fig, path)


def dimensions_plot(rows, path, *, title):
    """Bar chart: MSE ratio (random group / full QMC) with its interval, and the
    total Sobol' index of each group when present."""
    labels = [r["group"] for r in rows]
    ratio = np.array([r["mse_ratio"] for r in rows], float)
    lo = np.array([r["ratio_lo"] for r in rows], float)
    hi = np.array([r["ratio_hi"] for r in rows], float)
    has_idx = any(r.get("total_index") is not None for r in rows)
    fig = _figure(max(6.4, 0.55 * len(rows) + 2), 6.4 if has_idx else 4.4)
    fig.subplots_adjust(left=0.12, right=0.97, bottom=0.22 if not has_idx else 0.16, top=0.92, hspace=0.45)
    x = np.arange(len(rows))
    ax = fig.add_subplot(2 if has_idx else 1, 1, 1)
    ax.bar(x, ratio, color="tab:blue", alpha=0.8)
    ax.errorbar(x, ratio, yerr=[np.maximum(ratio - lo, 0), np.maximum(hi - ratio, 0)], fmt="none", ecolor="k",
                capsize=3, lw=1)
    ax.axhline(1.0, color="0.4", ls="--", lw=1)
    ax.set_xticks(x)
    ax.set_xticklabels(labels, rotation=45, ha="right", fontsize=8)
    ax.set_ylabel("MSE ratio (group random / all QMC)")
    ax.set_title(title, fontsize=10)
    if has_idx:
        ax = fig.add_subplot(2, 1, 2)
        s1 = np.array([np.nan if r.get("first_index") is None else r["first_index"] for r in rows], float)
        st = np.array([np.nan if r.get("total_index") is None else r["total_index"] for r in rows], float)
        ax.bar(x - 0.2, s1, width=0.4, label="first-order S (Saltelli)")
        ax.bar(x + 0.2, st, width=0.4, label="total S_T (Jansen)")
        ax.set_xticks(x)
        ax.set_xticklabels(labels, rotation=45, ha="right", fontsize=8)
        ax.set_ylabel("Sobol' index (MC estimator)")
        ax.legend(fontsize=8)
    return _save(fig, path)


def estimate_images_plot(panels, columns, path, *, title):
    """A grid of per-pixel error images (rows: samplers, columns: truth and estimates),
    log10 scale shared by each row.  ``panels``: list of (label, [2-D arrays])."""
    nr, nc = len(panels), len(columns)
    fig = _figure(2.4 * nc + 0.8, 2.3 * nr + 0.7)
    fig.subplots_adjust(left=0.1, right=0.92, bottom=0.03, top=0.9, wspace=0.08, hspace=0.25)
    for i, (label, imgs) in enumerate(panels):
        logs = [np.log10(np.maximum(np.asarray(a, float), 1e-12)) for a in imgs]
        finite = np.concatenate([g[np.isfinite(g) & (g > -12)].ravel() for g in logs]) if logs else np.zeros(0)
        lo, hi = (np.percentile(finite, [2, 98]) if finite.size else (-6, 0))     # zeros: the lowest colour
        im = None
        for j, g in enumerate(logs):
            ax = fig.add_subplot(nr, nc, i * nc + j + 1)
            im = ax.imshow(g, cmap="viridis", vmin=lo, vmax=hi, interpolation="nearest")
            ax.set_xticks([])
            ax.set_yticks([])
            if i == 0:
                ax.set_title(columns[j], fontsize=9)
            if j == 0:
                ax.set_ylabel(label, fontsize=8)
        if im is not None:
            cax = fig.add_axes([0.93, 0.9 - (i + 1) * 0.87 / nr + 0.02, 0.015, 0.87 / nr - 0.04])
            fig.colorbar(im, cax=cax, label="log10")
    fig.suptitle(title, fontsize=10)
    return _save(fig, path)
