"""Benchmark: integration error of the orthogonal-array samplers against Mitsuba 3's ``orthogonal``.

    PYTHONPATH=. python scripts/bench_oa.py [-o DIR] [--randomizations 64] [--max-q 71]

For the integrands exp-sum, genz-gaussian and disk of tracer/experiments/studies/integrands.py
in 2 and 4 dimensions, at n = q^2 for the primes q = 5 .. --max-q (Mitsuba's
``orthogonal`` only takes the square of a prime: any other sample count is rounded
up), it draws R independent randomizations of

    oa-bose with each randomization (jitter, multi-jitter, correlated-multi-jitter,
      cranley-patterson), through tracer.points (seeds 0 .. R-1),
    Mitsuba 3 ``orthogonal`` (strength 2) with jitter=true and jitter=false, variant
      llvm_ad_rgb: one sampler seeded with a wavefront of R sequences of n samples
      (set_samples_per_wavefront(n), seed(s, R n)), so sequence r is one pixel's
      randomization; dimension d is its d-th next_1d() (float32 values),
    and sobol:owen, pmj02, random through tracer.points as baselines,

and writes DIR/bench_oa.csv (integrand, dims, sampler, n, rmse, rmse_se) and
DIR/bench_oa_slopes.csv (least-squares slope of log RMSE vs log n with its standard
error), and prints the slopes.  Mitsuba's sampler is independent code (its own
Bose construction, Kensler permutations, TEA per-sequence seeds), so agreement of
the slopes is a check of ours.  Timings are not part of this benchmark.
"""
from __future__ import annotations

import argparse
import csv
import os
import sys

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
if ROOT not in sys.path:
    sys.path.insert(0, ROOT)

INTEGRANDS = ("exp-sum", "genz-gaussian", "disk")
DIMS = (2, 4)
OURS = (("oa-bose", "jitter"), ("oa-bose", "multi-jitter"), ("oa-bose", "correlated-multi-jitter"),
        ("oa-bose", "cranley-patterson"))
BASELINES = (("sobol", "owen"), ("pmj02", None), ("random", None))


def primes_between(lo, hi):
    return [p for p in range(max(lo, 2), hi + 1) if all(p % d for d in range(2, int(p ** 0.5) + 1))]


def tracer_points(name, randomize, n, dims, reps):
    """(reps, n, dims) points of tracer.points, seeds 0 .. reps-1."""
    from tracer.sampling import points
    return np.stack([points(name, n, dims, seed=r, randomize=randomize) for r in range(reps)])


def mitsuba_points(n, dims, reps, jitter, seed=0):
    """(reps, n, dims) points of Mitsuba 3's orthogonal sampler, one sequence per randomization."""
    import mitsuba as mi
    mi.set_variant("llvm_ad_rgb")
    s = mi.load_dict({"type": "orthogonal", "sample_count": n, "jitter": bool(jitter)})
    if s.sample_count() != n:
        raise ValueError(f"Mitsuba rounded sample_count {n} to {s.sample_count()}")
    s.set_samples_per_wavefront(n)
    s.seed(seed, reps * n)
    cols = [np.asarray(s.next_1d(), dtype=np.float64) for _ in range(dims)]
    return np.stack(cols, axis=1).reshape(reps, n, dims)


def rmse(f, pts):
    est = np.array([np.mean(f(x)) for x in pts])
    err2 = (est - f.exact) ** 2
    m = float(np.mean(err2))
    # standard error of the RMSE by the delta method: se(MSE) / (2 RMSE)
    se = float(np.std(err2, ddof=1) / np.sqrt(len(err2)) / (2 * np.sqrt(m))) if m > 0 else 0.0
    return np.sqrt(m), se


def slope(ns, errs):
    x, y = np.log(np.asarray(ns, float)), np.log(np.asarray(errs, float))
    A = np.stack([x, np.ones_like(x)], axis=1)
    coef, res, *_ = np.linalg.lstsq(A, y, rcond=None)
    dof = len(x) - 2
    s2 = float(np.sum((y - A @ coef) ** 2) / dof) if dof > 0 else float("nan")
    se = float(np.sqrt(s2 * np.linalg.inv(A.T @ A)[0, 0]))
    return float(coef[0]), se


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-o", "--output", default="bench_oa_out")
    ap.add_argument("--randomizations", type=int, default=64)
    ap.add_argument("--min-q", type=int, default=5)
    ap.add_argument("--max-q", type=int, default=71)
    ap.add_argument("--no-mitsuba", action="store_true")
    args = ap.parse_args(argv)
    from tracer.experiments.studies.integrands import integrand

    qs = primes_between(args.min_q, args.max_q)
    ns = [q * q for q in qs]
    R = args.randomizations
    sources = [(f"{n}:{r}" if r else n, (lambda n_, d_, name=n, rnd=r: tracer_points(name, rnd, n_, d_, R)))
               for n, r in OURS + BASELINES]
    if not args.no_mitsuba:
        sources += [("mitsuba-orthogonal:jitter", lambda n_, d_: mitsuba_points(n_, d_, R, True)),
                    ("mitsuba-orthogonal:centred", lambda n_, d_: mitsuba_points(n_, d_, R, False))]
    os.makedirs(args.output, exist_ok=True)
    rows, slopes = [], []
    for dims in DIMS:
        fs = [integrand(name, dims) for name in INTEGRANDS]
        for label, draw in sources:
            errs = {f.name: [] for f in fs}
            for n in ns:
                pts = draw(n, dims)
                for f in fs:
                    e, se = rmse(f, pts)
                    errs[f.name].append(e)
                    rows.append(dict(integrand=f.name, dims=dims, sampler=label, n=n, rmse=e, rmse_se=se))
            for f in fs:
                b, b_se = slope(ns, errs[f.name])
                slopes.append(dict(integrand=f.name, dims=dims, sampler=label, slope=b, slope_se=b_se,
                                   rmse_at_max_n=errs[f.name][-1]))
                print(f"{f.name:14s} {dims}D {label:34s} slope {b:+.3f} ± {b_se:.3f}  "
                      f"rmse(n={ns[-1]}) {errs[f.name][-1]:.3e}", flush=True)
    for fname, data in (("bench_oa.csv", rows), ("bench_oa_slopes.csv", slopes)):
        path = os.path.join(args.output, fname)
        tmp = path + ".tmp"
        with open(tmp, "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=list(data[0]))
            w.writeheader()
            w.writerows(data)
        os.replace(tmp, path)
    print(f"wrote {args.output}/bench_oa.csv and bench_oa_slopes.csv (n = {ns[0]} .. {ns[-1]}, R = {R})")


if __name__ == "__main__":
    main()
