"""Shared plumbing of the experiment runners: progress, cancellation, summaries."""
from __future__ import annotations

import math
import sys
import time

from ...base.labels import sampler_label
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


def series_summary(rows, *, xcol, level, seconds_col="seconds", extra=None, label=None):
    """Per-sampler statistics from finished rows grouped by x (n or spp).

    ``rows`` are dicts holding at least sampler, randomize, ``xcol``, and the
    per-x statistics already computed (rmse, rmse_lo, rmse_hi, log_rmse_se,
    bias, bias_se, seconds; optionally seconds_se).  ``label(row)`` names a
    row's curve (default ``sampler:randomize``).  Returns {label: dict}, in the
    order the curves first appear in ``rows``, with the fitted slope; each point
    has its MSE and efficiency 1 / (MSE seconds) with confidence intervals where
    the spreads over replicates are known: se(log MSE) = 2 se(log RMSE), se(log
    efficiency)^2 = se(log MSE)^2 + (se(seconds) / seconds)^2 (delta method),
    intervals exp(+- t se) around the value (Student t, replicates - 1 degrees
    of freedom).
    """
    label = label or (lambda row: sampler_label(row["sampler"], row["randomize"], row.get("options", "")))
    groups = {}
    for row in rows:
        groups.setdefault(label(row), []).append(row)
    out = {}
    for name, rs in groups.items():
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
                    "mse": mse, "bias": float(r["bias"]), "bias_se": float(r["bias_se"]), "seconds": sec,
                    "efficiency": (1.0 / (mse * sec)) if mse > 0 and sec > 0 else float("inf")}
            reps = int(r.get("replicates", 1) or 1)
            item.update(replicates=reps, mse_se_log=2.0 * float(r.get("log_rmse_se", float("nan"))),
                        seconds_se_log=float(r.get("seconds_se", float("nan"))) / sec if sec > 0 else float("nan"))
            item["mse_ci"] = _log_interval(mse, _parts(item, "mse"), level)
            item["efficiency_ci"] = _log_interval(item["efficiency"], _parts(item, "efficiency"), level)
            for k in extra or ():
                if k in r:
                    item[k] = r[k]
            per.append(item)
        entry["per_" + xcol] = per
        entry["efficiency"] = per[-1]["efficiency"] if per else None
        out[name] = entry
    return out


def _t_quantile(dof, level):
    from scipy.special import stdtrit
    return float(stdtrit(dof, 0.5 + level / 2))


def _parts(point, key):
    """The independent parts (se of a log, degrees of freedom) of log(point[key]): log MSE has one,
    log efficiency = -log MSE - log seconds two."""
    dof = point["replicates"] - 1
    parts = [(point["mse_se_log"], dof)]
    if key == "efficiency":
        parts.append((point["seconds_se_log"], dof))
    return parts


def _log_interval(value, parts, level):
    """[lo, hi] = value * exp(-+ t se) with se^2 the sum of the parts' se^2 and Student's t with
    the Welch-Satterthwaite degrees of freedom (sum se_i^2)^2 / sum(se_i^4 / dof_i); NaNs
    where a spread is unknown (one replicate)."""
    if not (value > 0 and math.isfinite(value)) or not parts or any(
            not math.isfinite(se) or dof < 1 for se, dof in parts):
        return [float("nan"), float("nan")]
    var = sum(se * se for se, _ in parts)
    if var == 0.0:
        return [value, value]
    dof = var * var / sum(se ** 4 / d for se, d in parts)
    h = _t_quantile(dof, level) * math.sqrt(var)
    return [value * math.exp(-h), value * math.exp(h)]


def add_baseline_ratios(summary, *, baseline, xcol, level):
    """Each curve's MSE and efficiency as ratios to the ``baseline`` curve's at the same x,
    with confidence intervals (the log ratio's variance is the sum of both curves' parts, the
    curves' replicates being independent; Student t with Welch-Satterthwaite degrees of
    freedom, :func:`_log_interval`).  Adds ``mse_ratio``, ``mse_ratio_ci``,
    ``efficiency_ratio``, ``efficiency_ratio_ci`` to every point and ``baseline`` to every
    curve; a curve's points without a baseline point at their x get None."""
    base = summary.get(baseline)
    if base is None:
        return
    base_points = {p[xcol]: p for p in base["per_" + xcol]}
    for label, entry in summary.items():
        if not isinstance(entry, dict) or "per_" + xcol not in entry:
            continue
        entry["baseline"] = baseline
        for p in entry["per_" + xcol]:
            b = base_points.get(p[xcol])
            for key in ("mse", "efficiency"):
                p[f"{key}_ratio"], p[f"{key}_ratio_ci"] = _ratio(p, b, key, level)


def _ratio(p, b, key, level):
    if b is None or not (b[key] > 0 and math.isfinite(b[key])) or not math.isfinite(p[key]):
        return None, None
    if p is b:
        return 1.0, [1.0, 1.0]
    ratio = p[key] / b[key]
    return ratio, _log_interval(ratio, _parts(p, key) + _parts(b, key), level)


MIN_FIT_POINTS = 5


def fit_warnings(summary, *, xcol):
    """A warning (set as ``fit_warning`` on the curve, and returned as a list) for every slope
    resting on fewer than MIN_FIT_POINTS values of x: its interval then has k - 2 degrees of
    freedom (3 values: one), too few to tell rates apart."""
    out = []
    for label, entry in summary.items():
        if not isinstance(entry, dict) or "per_" + xcol not in entry:
            continue
        k = int(entry.get("fit_points") or 0)
        warning = None
        if entry.get("slope") is not None and k < MIN_FIT_POINTS:
            warning = (f"{label}: slope fitted on {k} {xcol} values (fewer than {MIN_FIT_POINTS}; "
                       f"its interval has {max(k - 2, 0)} degree{'s' if k - 2 != 1 else ''} of freedom)")
            out.append(warning)
        entry["fit_warning"] = warning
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
