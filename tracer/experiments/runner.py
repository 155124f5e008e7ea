"""Shared plumbing of the experiment runners: progress, cancellation, summaries."""
from __future__ import annotations

import math
import sys
import time

from ..labels import sampler_label
from .convergence import error_stats, fit_slope


class Cancelled(Exception):
    """Raised inside a runner when its cancel callback says stop (rows so far are kept)."""


def stop_check(cancel):
    """Normalise ``cancel`` (None, a callable or a threading.Event) to a callable."""
    if cancel is None:
        return lambda: False
    if hasattr(cancel, "is_set"):
        return cancel.is_set
    if callable(cancel):
        return cancel
    raise TypeError("cancel must be None, a callable or a threading.Event")


class ProgressBar:
    """A one-line terminal progress bar on stderr: ``[#####.....] 12/40 label  ETA 0:12``."""

    def __init__(self, stream=None, width=28):
        self.stream = stream or sys.stderr
        self.width = width
        self.t0 = time.perf_counter()
        self._last = -1e9
        self._tty = hasattr(self.stream, "isatty") and self.stream.isatty()

    def __call__(self, done, total, text=""):
        now = time.perf_counter()
        # redraw at most 10x/s on a terminal; one line per 5 s in logs (and the final line)
        if done < total and now - self._last < (0.1 if self._tty else 5.0):
            return
        self._last = now
        frac = done / total if total else 1.0
        fill = int(round(frac * self.width))
        elapsed = now - self.t0
        eta = elapsed / done * (total - done) if done else float("nan")
        eta_text = "--:--" if not math.isfinite(eta) else f"{int(eta // 60)}:{int(eta % 60):02d}"
        line = f"[{'#' * fill}{'.' * (self.width - fill)}] {done}/{total} {text}  ETA {eta_text}"
        if self._tty:
            self.stream.write("\r" + line[:150].ljust(150))
            if done >= total:
                self.stream.write("\n")
        else:
            self.stream.write(line + "\n")
        self.stream.flush()


def series_summary(rows, *, xcol, level, seconds_col="seconds", extra=None):
    """Per-sampler statistics from finished rows grouped by x (n or spp).

    ``rows`` are dicts holding at least sampler, randomize, ``xcol``, and the
    per-x statistics already computed (rmse, rmse_lo, rmse_hi, log_rmse_se,
    bias, bias_se, seconds).  Returns {label: dict} with the fitted slope.
    """
    groups = {}
    for row in rows:
        groups.setdefault(sampler_label(row["sampler"], row["randomize"], row.get("options", "")), []).append(row)
    out = {}
    for label, rs in groups.items():
        rs = sorted(rs, key=lambda r: r[xcol])
        xs = [int(r[xcol]) for r in rs]
        rm = [float(r["rmse"]) for r in rs]
        lse = [float(r.get("log_rmse_se", float("nan"))) for r in rs]
        entry = {"sampler": rs[0]["sampler"], "randomize": rs[0]["randomize"], "options": rs[0].get("options", "")}
        try:
            fit = fit_slope(xs, rm, log_se=lse if all(math.isfinite(v) for v in lse) else None, level=level)
            entry.update(slope=fit.slope, slope_ci=list(fit.slope_ci), slope_se=fit.slope_se,
                         intercept=fit.intercept, level=level, fit_points=fit.points, fit_excluded=fit.excluded)
        except ValueError as exc:
            entry.update(slope=None, slope_ci=None, slope_se=None, intercept=None, level=level, fit_points=0,
                         fit_note=str(exc))
        per = []
        for r in rs:
            mse = float(r["rmse"]) ** 2
            sec = float(r[seconds_col])
            item = {xcol: int(r[xcol]), "rmse": float(r["rmse"]), "rmse_ci": [float(r["rmse_lo"]), float(r["rmse_hi"])],
                    "bias": float(r["bias"]), "bias_se": float(r["bias_se"]), "seconds": sec,
                    "efficiency": (1.0 / (mse * sec)) if mse > 0 and sec > 0 else float("inf")}
            for k in extra or ():
                if k in r:
                    item[k] = r[k]
            per.append(item)
        entry["per_" + xcol] = per
        entry["efficiency"] = per[-1]["efficiency"] if per else None
        out[label] = entry
    return out


def add_predictions(summary, *, xcol, target):
    """Predicted sample count and seconds to reach ``target`` RMSE for each fitted sampler."""
    for entry in summary.values():
        if not isinstance(entry, dict) or entry.get("slope") is None:
            continue
        per = entry["per_" + xcol]
        slope, icpt = entry["slope"], entry["intercept"]
        if slope >= 0 or not (target > 0):
            n_pred = float("inf")
        else:
            n_pred = math.exp((math.log(target) - icpt) / slope)
        # seconds per sample from the largest count (least dominated by fixed costs)
        sec_per = per[-1]["seconds"] / per[-1][xcol] if per and per[-1][xcol] else float("nan")
        entry["target"] = {"rmse": target, xcol: n_pred, "seconds": n_pred * sec_per}


def stats_row(estimates, truth, *, level, squared_errors=None):
    """The statistic columns of a result row."""
    s = error_stats(estimates, truth, level=level, squared_errors=squared_errors)
    return {"rmse": s.rmse, "rmse_lo": s.rmse_ci[0], "rmse_hi": s.rmse_ci[1], "bias": s.bias,
            "bias_se": s.bias_se, "log_rmse_se": s.log_rmse_se, "replicates": s.replicates}
