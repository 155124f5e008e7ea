"""Synthetic, realistic inputs for the figure builders (figure-layout tests): study and
integrate summaries with five samplers and long labels, eight sample counts 1..128,
confidence intervals; dimension rows with S_T > 1; error spectra over seeds."""
from __future__ import annotations

import math

import numpy as np

LABELS = ["random:none", "sobol:owen", "padded-pmj02:owen outline=8", "oa-bush{strength=3}:jitter",
          "halton:permute outline=8"]
SLOPES = [-0.5, -0.75, -0.9, -0.6, -0.7]
SPP = [1, 2, 4, 8, 16, 32, 64, 128]


def _per(xcol, xs, slope, c, seconds_per, base=None, rng=None, ratios=True):
    per = []
    for k, x in enumerate(xs):
        rmse = c * x ** slope * math.exp(0.05 * rng.standard_normal())
        sec = seconds_per * x + 0.01
        eff = 1.0 / (rmse * rmse * sec)
        p = {xcol: x, "rmse": rmse, "rmse_ci": [rmse * 0.85, rmse * 1.18], "seconds": sec,
             "seconds_ci": [sec * 0.97, sec * 1.03], "efficiency": eff, "efficiency_ci": [eff * 0.7, eff * 1.35],
             "bias": 0.0, "bias_se": 0.0}
        if ratios and base is not None:
            b = base[k]
            mr = (rmse / b["rmse"]) ** 2
            er = eff / b["efficiency"]
            p.update(mse_ratio=mr, mse_ratio_ci=[mr * 0.7, mr * 1.4], efficiency_ratio=er,
                     efficiency_ratio_ci=[er * 0.68, er * 1.45])
        per.append(p)
    return per


def study_summary(*, ratios=True, new_run=True, spp=SPP, labels=LABELS, seed=1, peers=False):
    """A study summary.json as the extended study writes it (``new_run``: run["render"],
    "resolution", "baseline"; ``ratios``: the per-spp ratio fields; ``peers``: Cycles' own
    curve, as ``--reference cycles`` adds it)."""
    rng = np.random.default_rng(seed)
    out = {}
    base = None
    for label, slope in zip(labels, SLOPES * 4):
        per = _per("spp", spp, slope, 0.08, 0.002 * (1.3 if "outline" in label else 1.0), base, rng, ratios)
        if base is None:
            base = per
            if ratios:
                for p in per:
                    p.update(mse_ratio=1.0, mse_ratio_ci=[1.0, 1.0], efficiency_ratio=1.0,
                             efficiency_ratio_ci=[1.0, 1.0])
        out[label] = {"per_spp": per, "slope": slope + 0.01, "slope_ci": [slope - 0.08, slope + 0.1],
                      "fit_warning": None if len(spp) >= 5 else f"fit on {len(spp)} spp values (< 5)",
                      "efficiency": per[-1]["efficiency"]}
    run = {"command": "study", "samplers": list(labels), "spp": list(spp), "seeds": 8, "scene": "cornell"}
    if new_run:
        run.update(baseline=labels[0], resolution=[64, 48],
                   render={"integrator": "path", "outline_samples": [1, 8], "mapping": "sobol", "max_depth": 5})
    else:
        run.update(integrator="path", mapping="sobol", max_depth=5)
    summary = {"run": run, **out}
    if peers:
        per = _per("spp", spp, -0.55, 0.06, 0.0015, None, rng, False)
        summary["peers"] = {"cycles:tabulated-sobol": {"per_spp": per, "slope": -0.55, "slope_ci": [-0.6, -0.5]}}
    return summary


def integrate_summary(*, ratios=True, ns=(16, 32, 64, 128, 256, 512, 1024, 2048)):
    rng = np.random.default_rng(2)
    labels = ["random:none", "sobol:owen", "halton:permute", "padded-pmj02:owen", "oa-bush{strength=3}:jitter"]
    slopes = [-0.5, -1.45, -1.2, -1.3, -1.0]
    out, base = {}, None
    for label, slope in zip(labels, slopes):
        per = _per("n", list(ns), slope, 0.3, 2e-6, base, rng, ratios)
        if base is None:
            base = per
        out[label] = {"per_n": per, "slope": slope, "slope_ci": [slope - 0.05, slope + 0.05], "fit_warning": None}
    run = {"command": "integrate", "integrand": "genz-oscillatory", "dims": 4, "randomizations": 32,
           "samplers": labels, "baseline": labels[0], "variation_hk": 3.25}
    return {"run": run, **out}


def koksma_rows():
    rng = np.random.default_rng(3)
    rows = []
    for s, r in (("sobol", "none"), ("halton", "none"), ("random", "none"), ("padded-pmj02", "owen")):
        for n in (16, 64, 256, 1024):
            d = 1.5 / n ** (0.9 if s != "random" else 0.5)
            rows.append({"sampler": s, "randomize": r, "n": n, "bound": 3.25 * d,
                         "abs_error": 3.25 * d * 10 ** rng.uniform(-3, -0.2)})
    return rows


def dimension_rows():
    from tracer.experiments.analysis.dimensions import group_label
    groups = ["pixel", "lens", "time", "bounce1.light", "bounce1.pick", "bounce1.bsdf", "bounce1.rr",
              "bounce2.light", "bounce2.bsdf", "bounce3+"]
    rng = np.random.default_rng(4)
    rows = []
    for k, g in enumerate(groups):
        ratio = 1.0 + 3.0 * rng.random()
        s = max(0.0, 0.3 * rng.random())
        t = s + 0.2 * rng.random()
        if k == 3:
            t = 1.07             # S_T > 1: only through estimator noise
        rows.append({"group": g, "label": group_label(g), "dims": f"{2 * k},{2 * k + 1}", "used": True,
                     "mse_ratio": ratio, "ratio_lo": ratio * 0.8, "ratio_hi": ratio * 1.25,
                     "first_index": s, "first_lo": s - 0.05, "first_hi": s + 0.06,
                     "total_index": t, "total_lo": t - 0.08, "total_hi": t + 0.09})
    return rows
