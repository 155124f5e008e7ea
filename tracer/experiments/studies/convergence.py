"""Error statistics over independent randomizations and log-log slope fits.

An RQMC (or MC) experiment gives, for each sample count n, R independent
estimates; with a known truth their squared errors e_r^2 give

* ``rmse`` = sqrt(mean e_r^2), with a confidence interval from the chi-square
  distribution with R degrees of freedom (exact for Gaussian errors; a guide
  otherwise) -- or, for images, where each replicate's e_r^2 is already a mean
  over many pixels, from a Student-t interval of the mean of the e_r^2;
* ``bias`` = mean(estimate) - truth, with standard error s / sqrt(R)
  (RQMC error bars, scipy ``qmc_quad``; Owen 2013 ch. 17);
* the standard error of log(rmse) by the delta method,
  se(log rmse) = sd(e_r^2) / (2 sqrt(R) mean(e_r^2)).

The convergence slope is the least-squares slope of log rmse on log n.  Its
standard error is the larger of (a) the residual-based OLS standard error
(which sees model misfit: pre-asymptotic curvature, Halton's oscillation) and
(b) the standard error propagated from the per-point se(log rmse) (which sees
the replicate noise even when the points happen to lie on a line).  The
confidence interval uses Student's t with k - 2 degrees of freedom (normal when
only (b) is available, k = 2).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, asdict

import numpy as np


@dataclass(frozen=True)
class ErrorStats:
    """Error statistics of R estimates of a known value (see module doc)."""

    rmse: float
    rmse_ci: tuple
    bias: float
    bias_se: float
    log_rmse_se: float
    replicates: int


def error_stats(estimates, truth, *, level=0.95, squared_errors=None):
    """Statistics of R independent estimates of ``truth``.

    Parameters
    ----------
    estimates : array_like, shape (R,)
        Independent estimates (one per randomization / seed).
    truth : float
        The exact value (or the reference).
    level : float, optional
        Confidence level of ``rmse_ci`` (default 0.95).
    squared_errors : array_like, shape (R,), optional
        Per-replicate squared errors to use instead of (estimate - truth)^2
        (images: the per-render MSE over pixels).

    Returns
    -------
    ErrorStats
    """
    from scipy.special import chdtri, stdtrit   # scipy.special: light import (scipy.stats takes ~0.6 s)

    est = np.asarray(estimates, dtype=np.float64).ravel()
    r = est.size
    if r < 1:
        raise ValueError("error_stats needs at least one estimate")
    alpha = 1.0 - level
    if squared_errors is None:
        # one squared error per replicate: chi-square with R degrees of freedom
        e2 = (est - truth) ** 2
        mse = float(np.mean(e2))
        # chi2.ppf(q, r) = chdtri(r, 1 - q)
        lo = math.sqrt(mse * r / chdtri(r, alpha / 2)) if mse > 0 else 0.0
        hi = math.sqrt(mse * r / chdtri(r, 1 - alpha / 2)) if mse > 0 else 0.0
    else:
        # per-replicate MSEs over many pixels: Student-t interval of their mean
        e2 = np.asarray(squared_errors, np.float64).ravel()
        mse = float(np.mean(e2))
        if r > 1:
            half = stdtrit(r - 1, 1 - alpha / 2) * float(np.std(e2, ddof=1)) / math.sqrt(r)
        else:
            half = float("nan")
        lo = math.sqrt(max(mse - half, 0.0)) if math.isfinite(half) else float("nan")
        hi = math.sqrt(mse + half) if math.isfinite(half) else float("nan")
    bias = float(np.mean(est) - truth)
    bias_se = float(np.std(est, ddof=1) / math.sqrt(r)) if r > 1 else float("nan")
    if r > 1 and mse > 0:
        log_se = float(np.std(e2, ddof=1) / (2.0 * math.sqrt(r) * mse))
    else:
        log_se = float("nan")
    return ErrorStats(math.sqrt(mse), (lo, hi), bias, bias_se, log_se, r)


@dataclass(frozen=True)
class SlopeFit:
    """Least-squares fit log(err) = intercept + slope * log(n).

    Attributes
    ----------
    slope, intercept : float
    slope_se : float
    slope_ci : tuple of float
        (low, high) at ``level``.
    level : float
    points : int
        Number of (n, err) points used.
    excluded : list
        n values left out (zero or non-finite error).
    """

    slope: float
    intercept: float
    slope_se: float
    slope_ci: tuple
    level: float
    points: int
    excluded: list

    def predict(self, n):
        """Fitted error at ``n``."""
        return math.exp(self.intercept + self.slope * math.log(n))

    def n_for(self, target):
        """Sample count at which the fitted line reaches ``target`` (inf if it never does)."""
        if not (target > 0) or self.slope >= 0:
            return float("inf")
        return math.exp((math.log(target) - self.intercept) / self.slope)

    def as_dict(self):
        d = asdict(self)
        d["slope_ci"] = list(self.slope_ci)
        return d


def fit_slope(n, err, *, log_se=None, level=0.95):
    """Fit the log-log convergence slope of ``err`` against ``n`` with a CI.

    Parameters
    ----------
    n : array_like, shape (k,)
        Sample counts (> 0).
    err : array_like, shape (k,)
        Errors (RMSE); points with err <= 0 or non-finite are excluded.
    log_se : array_like, shape (k,), optional
        Standard error of log(err) per point (from :func:`error_stats`).
    level : float, optional
        Confidence level (default 0.95).

    Returns
    -------
    SlopeFit

    Raises
    ------
    ValueError
        Fewer than two usable points, or fewer than two distinct n.
    """
    from scipy.special import ndtri, stdtrit

    n = np.asarray(n, dtype=np.float64).ravel()
    err = np.asarray(err, dtype=np.float64).ravel()
    if n.shape != err.shape:
        raise ValueError(f"fit_slope: n and err differ in length ({n.size} vs {err.size})")
    ok = np.isfinite(err) & (err > 0) & (n > 0)
    excluded = [float(v) for v in n[~ok]]
    x, y = np.log(n[ok]), np.log(err[ok])
    k = x.size
    if k < 2 or np.ptp(x) == 0:
        raise ValueError(f"a slope needs errors at two or more distinct sample counts, got {k} usable point(s)")
    xm = x.mean()
    sxx = float(np.sum((x - xm) ** 2))
    slope = float(np.sum((x - xm) * (y - y.mean())) / sxx)
    intercept = float(y.mean() - slope * xm)
    se_candidates = []
    if k > 2:
        resid = y - (intercept + slope * x)
        se_candidates.append(math.sqrt(float(np.sum(resid ** 2)) / (k - 2) / sxx))
    if log_se is not None:
        s = np.asarray(log_se, dtype=np.float64).ravel()[ok]
        if np.all(np.isfinite(s)):
            w = (x - xm) / sxx
            se_candidates.append(math.sqrt(float(np.sum(w ** 2 * s ** 2))))
    if not se_candidates:
        se, q = float("nan"), float("nan")
    else:
        se = max(se_candidates)
        q = stdtrit(k - 2, 0.5 + level / 2) if k > 2 else ndtri(0.5 + level / 2)
    ci = (slope - q * se, slope + q * se)
    return SlopeFit(slope, intercept, se, ci, level, int(k), excluded)
