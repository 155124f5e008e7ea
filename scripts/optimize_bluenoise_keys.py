#!/usr/bin/env python
"""Optimize the per-pixel key (and rank) tiles of ``sobol-bluenoise`` and ``pmj02-bluenoise``.

    PYTHONPATH=. python scripts/optimize_bluenoise_keys.py [--seed 1] [--tile 64]
        [--integrands 1024] [--swaps 300] [-o tracer/sampling/data/bluenoise_keys.npz]

Deterministic from ``--seed``: every random draw is a SplitMix64 stream of the
seed (no platform RNG), every sum has a fixed order.

Method (Heitz, Belcour, Ostromoukhov, Coeurjolly, Iehl 2019, SIGGRAPH Talks;
OpenQMC's optimiser, AcademySoftwareFoundation/openqmc ``src/tools/lib/optimise.cpp``):

* Test integrands: M oriented 2-D Heavisides f(x) = [n . x > n . c] with the
  direction angle uniform in [0, 2 pi) and the point c uniform in the unit square.
* A pixel configuration is a 32-bit key (and, for Sobol', a rank r < N); its
  error vector e in R^M holds the N-sample estimates of the M integrands through
  the sampler's own point functions (``tracer.sampling.bluenoise.sobol_bn_u32``,
  ``pmj_bn_u32``), centred and scaled per integrand by the mean and standard
  deviation over the tile's pool of configurations (the true integrals cancel:
  the pool is only permuted).
* Objective (to minimize): the Gaussian-weighted correlation of neighbouring
  errors on the torus,

      rho = sum_p sum_{d != 0, |dx|,|dy| <= R} w(d) <e_p, e_{p+d}>
            / (sum_d w(d) * sum_p |e_p|^2),       w(d) = exp(-|d|^2 / sigma^2),

  with sigma = 2.1 pixels and R = 6 (OpenQMC's kernel).  Since
  sum w |e_p - e_q|^2 = 2 W sum |e_p|^2 - 2 sum w <e_p, e_q>, this is the same as
  maximizing OpenQMC's energy; rho is about 0 for random keys and negative when
  neighbouring errors cancel (less low-frequency error power: blue noise).
* Keys stage, per target N: T^2 distinct random keys, then greedy random swaps
  of two pixels' configurations, kept when rho decreases (``--swaps`` candidate
  swaps per pixel); each candidate costs O(M) with the blurred field
  B_p = sum_d w(d) e_{p+d} kept up to date (O(M R^2) per accepted swap).  The
  N-sample point set of a Sobol' configuration does not depend on its rank
  (i XOR r for i < N covers [0, N)).
* Ranks (Sobol' only) are random, independent of the keys.  ``--optimize-ranks``
  instead lets every pixel decide, for b = log2 N - 1 down to 0, whether to flip
  bit b of its rank (which half of its 2^(b+1)-sample block comes first), by
  greedy sweeps on the 2^b-sample errors (OpenQMC's ranks stage): the smaller
  prefixes become blue too, but the choice depends on the points, which biases
  their distribution (measured, tile 64, N = 16: the first sample's x below 0.1
  in 12.8% of the pixels instead of 10%, six standard errors), so it is off.
  pmj02 prefixes are fixed sets: its tiles are optimized for N only.

Output: an .npz with ``tile``, ``levels`` (N = 1, 2, 4, 8, 16), ``sobol_keys``
uint32[L, T, T], ``sobol_ranks`` uint8[L, T, T], ``pmj02_keys`` uint32[L, T, T],
``pmj02_seed``/``pmj02_tables``/``pmj02_crc`` (which pmj02 tables the keys
were fitted to), the parameters and, per sampler and level, rho before and after
on the training integrands and on M held-out ones.  Written atomically.

Run time (tile 64, 1024 integrands, 300 swaps per pixel, the shared 2-core
development machine under load): 5 to 9 minutes for all ten tiles (printed at the end).
"""
from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np
from numba import njit

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from tracer.sampling.bluenoise import TABLE_PATH, pmj02_prefix_crc, pmj_bn_u32, sobol_bn_u32  # noqa: E402
from tracer.sampling.hashing import mix64  # noqa: E402
from tracer.sampling.pmj02 import PMJ02_TABLES, pmj02_tables  # noqa: E402
from tracer.sampling.sobol_matrices import sobol_byte_tables  # noqa: E402

LEVELS = (1, 2, 4, 8, 16)
SIGMA = 2.1
RADIUS = 6
GOLDEN = np.uint64(0x9E3779B97F4A7C15)


# ------------------------------------------------------------------ randomness
@njit(cache=False)
def _next(state):
    state = state + GOLDEN
    return state, mix64(state)


@njit(cache=False)
def _uniform(state):
    state, r = _next(state)
    return state, np.float64(r >> np.uint64(11)) * (1.0 / 9007199254740992.0)


def _mix64_int(x):
    """SplitMix64 finaliser on a Python int (same as tracer.sampling.hashing.mix64)."""
    m = (1 << 64) - 1
    x &= m
    x = ((x ^ (x >> 30)) * 0xBF58476D1CE4E5B9) & m
    x = ((x ^ (x >> 27)) * 0x94D049BB133111EB) & m
    return x ^ (x >> 31)


def stream_state(seed, *labels):
    """A SplitMix64 state for (seed, labels...)."""
    s = _mix64_int(seed)
    for lab in labels:
        s = _mix64_int(s ^ ((lab * 0xD1B54A32D192ED03 + 0x8CB92BA72F3D8DD7) & ((1 << 64) - 1)))
    return np.uint64(s)


@njit(cache=False)
def _words(count, state):
    out = np.zeros(count, np.uint32)
    for k in range(count):
        state, r = _next(state)
        out[k] = np.uint32(r >> np.uint64(32))
    return out


def distinct_keys(count, state):
    """``count`` distinct 32-bit keys: the stream's words with repeats dropped."""
    words = _words(2 * count + 64, state)
    _, first = np.unique(words, return_index=True)
    keep = np.sort(first)
    if keep.size < count:
        raise RuntimeError("too many repeated keys")
    return words[keep[:count]]


@njit(cache=False)
def heavisides(m, state):
    """(nx, ny, c) rows: f(x) = 1 iff nx x + ny y > c (oriented Heaviside edges)."""
    h = np.zeros((m, 3))
    for j in range(m):
        state, a = _uniform(state)
        state, px = _uniform(state)
        state, py = _uniform(state)
        nx = np.cos(2.0 * np.pi * a)
        ny = np.sin(2.0 * np.pi * a)
        h[j, 0] = nx
        h[j, 1] = ny
        h[j, 2] = nx * px + ny * py
    return h


# ------------------------------------------------------------------ error vectors
@njit(cache=False)
def _accumulate(x, y, h, row, scale):
    for j in range(h.shape[0]):
        if h[j, 0] * x + h[j, 1] * y > h[j, 2]:
            row[j] += scale


@njit(cache=False)
def sobol_estimates(keys, ranks, nsamp, sob, h):
    """N-sample estimates (P, M) of the pixels' Sobol' configurations (key, rank)."""
    p = keys.size
    out = np.zeros((p, h.shape[0]))
    inv = 1.0 / nsamp
    for q in range(p):
        for i in range(nsamp):
            x = np.float64(sobol_bn_u32(sob, 0, keys[q], ranks[q], np.uint64(i), 0)) * (1.0 / 4294967296.0)
            y = np.float64(sobol_bn_u32(sob, 0, keys[q], ranks[q], np.uint64(i), 1)) * (1.0 / 4294967296.0)
            _accumulate(x, y, h, out[q], inv)
    return out


@njit(cache=False)
def pmj_estimates(keys, nsamp, tab, log2n, ntab, h):
    """N-sample estimates (P, M) of the pixels' pmj02 configurations (key)."""
    p = keys.size
    out = np.zeros((p, h.shape[0]))
    inv = 1.0 / nsamp
    for q in range(p):
        for i in range(nsamp):
            x = np.float64(pmj_bn_u32(tab, 0, log2n, ntab, keys[q], np.uint64(i), 0)) * (1.0 / 4294967296.0)
            y = np.float64(pmj_bn_u32(tab, 0, log2n, ntab, keys[q], np.uint64(i), 1)) * (1.0 / 4294967296.0)
            _accumulate(x, y, h, out[q], inv)
    return out


def standardize(est, ref=None):
    """Centre and scale every integrand's column by the pool's mean and std (``ref``: the pool)."""
    ref = est if ref is None else ref
    mu = ref.mean(axis=0)
    sd = ref.std(axis=0)
    sd[sd <= 0] = np.inf
    return np.ascontiguousarray((est - mu) / sd)


# ------------------------------------------------------------------ energy
def kernel(sigma=SIGMA, radius=RADIUS):
    d = np.arange(-radius, radius + 1, dtype=np.float64)
    w = np.exp(-(d[:, None] ** 2 + d[None, :] ** 2) / sigma ** 2)
    w[radius, radius] = 0.0
    return w


@njit(cache=False)
def blurred(e, t, w):
    """B_p = sum_{d != 0} w(d) e_{p+d} on the t x t torus (e: (t*t, M), row = y * t + x)."""
    r = (w.shape[0] - 1) // 2
    b = np.zeros_like(e)
    m = e.shape[1]
    for y in range(t):
        for x in range(t):
            p = y * t + x
            for dy in range(-r, r + 1):
                for dx in range(-r, r + 1):
                    wd = w[dy + r, dx + r]
                    if wd == 0.0:
                        continue
                    q = ((y + dy) % t) * t + (x + dx) % t
                    for j in range(m):
                        b[p, j] += wd * e[q, j]
    return b


def rho(e, t, w):
    """The objective: Gaussian-weighted neighbour correlation of the error field."""
    b = blurred(e, t, w)
    return float(np.sum(e * b) / (w.sum() * np.sum(e * e)))


@njit(cache=False)
def _add_window(b, t, w, p, d, sign):
    r = (w.shape[0] - 1) // 2
    y0 = p // t
    x0 = p % t
    m = d.size
    for dy in range(-r, r + 1):
        for dx in range(-r, r + 1):
            wd = w[dy + r, dx + r]
            if wd == 0.0:
                continue
            q = ((y0 + dy) % t) * t + (x0 + dx) % t
            for j in range(m):
                b[q, j] += sign * wd * d[j]


@njit(cache=False)
def _weight(t, w, a, b):
    r = (w.shape[0] - 1) // 2
    dx = (b % t - a % t) % t
    dy = (b // t - a // t) % t
    if dx > t // 2:
        dx -= t
    if dy > t // 2:
        dy -= t
    if abs(dx) > r or abs(dy) > r:
        return 0.0
    return w[dy + r, dx + r]


@njit(cache=False)
def swap_optimize(e, perm, t, w, candidates, state):
    """Greedy random pixel swaps of the rows of e (and of perm) that lower sum_p <e_p, B_p>.
    Returns (accepted swaps, energy change)."""
    p_count = t * t
    b = blurred(e, t, w)
    m = e.shape[1]
    d = np.zeros(m)
    accepted = 0
    total = 0.0
    for _ in range(candidates):
        state, r = _next(state)
        a = np.int64(r % np.uint64(p_count))
        state, r = _next(state)
        c = np.int64(r % np.uint64(p_count))
        if a == c:
            continue
        dot = 0.0
        nn = 0.0
        for j in range(m):
            d[j] = e[c, j] - e[a, j]
            dot += d[j] * (b[a, j] - b[c, j])
            nn += d[j] * d[j]
        delta = 2.0 * dot - 2.0 * _weight(t, w, a, c) * nn
        if delta < 0.0:
            for j in range(m):
                tmp = e[a, j]
                e[a, j] = e[c, j]
                e[c, j] = tmp
            tp = perm[a]
            perm[a] = perm[c]
            perm[c] = tp
            _add_window(b, t, w, a, d, 1.0)
            _add_window(b, t, w, c, d, -1.0)
            accepted += 1
            total += delta
    return accepted, total


@njit(cache=False)
def flip_optimize(e0, e1, choice, t, w, sweeps, state):
    """Greedy per-pixel choice between two error vectors (e0 / e1 rows, choice 0/1) by
    sweeps in random order; returns the number of flips."""
    p_count = t * t
    m = e0.shape[1]
    cur = np.zeros_like(e0)
    for p in range(p_count):
        for j in range(m):
            cur[p, j] = e1[p, j] if choice[p] else e0[p, j]
    b = blurred(cur, t, w)
    order = np.arange(p_count)
    d = np.zeros(m)
    flips = 0
    for _ in range(sweeps):
        for k in range(p_count - 1, 0, -1):         # Fisher-Yates with the stream
            state, r = _next(state)
            j = np.int64(r % np.uint64(k + 1))
            tmp = order[k]
            order[k] = order[j]
            order[j] = tmp
        changed = 0
        for p in order:
            dot = 0.0
            for j in range(m):
                other = e0[p, j] if choice[p] else e1[p, j]
                d[j] = other - cur[p, j]
                dot += d[j] * b[p, j]
            if 2.0 * dot < 0.0:
                choice[p] = 1 - choice[p]
                for j in range(m):
                    cur[p, j] += d[j]
                _add_window(b, t, w, p, d, 1.0)
                changed += 1
        flips += changed
        if changed == 0:
            break
    return flips


# ------------------------------------------------------------------ driver
def optimize_sobol(level, t, h_train, h_test, w, args, sob):
    n_pix = t * t
    keys = distinct_keys(n_pix, stream_state(args.seed, 1, level))
    e = standardize(sobol_estimates(keys, np.zeros(n_pix, np.uint32), level, sob, h_train))
    perm = np.arange(n_pix)
    before = rho(e, t, w)
    swap_optimize(e, perm, t, w, args.swaps * n_pix, stream_state(args.seed, 2, level))
    after = rho(e, t, w)
    keys = keys[perm]
    ranks = (_words(n_pix, stream_state(args.seed, 3, level)) % np.uint32(level)).astype(np.uint32)
    b = level.bit_length() - 2 if args.optimize_ranks else -1
    while b >= 0:
        bit = np.uint32(1 << b)
        e0 = sobol_estimates(keys, ranks, 1 << b, sob, h_train)
        e1 = sobol_estimates(keys, ranks ^ bit, 1 << b, sob, h_train)
        both = np.concatenate([e0, e1])
        choice = np.zeros(n_pix, np.int64)
        flip_optimize(standardize(e0, both), standardize(e1, both), choice, t, w, args.sweeps,
                      stream_state(args.seed, 4, level, b))
        ranks = np.where(choice == 1, ranks ^ bit, ranks).astype(np.uint32)
        b -= 1
    report = {}
    for name, hs in (("train", h_train), ("test", h_test)):
        for n in sorted({1 << k for k in range(level.bit_length())}):
            est = sobol_estimates(keys, ranks, n, sob, hs)
            shuffled = est[np.argsort(distinct_keys(n_pix, stream_state(args.seed, 9, level, n)))]
            report[f"{name}_{n}"] = (rho(standardize(shuffled), t, w), rho(standardize(est), t, w))
    return keys, ranks, before, after, report


def optimize_pmj(level, t, h_train, h_test, w, args, tab, ntab):
    n_pix = t * t
    keys = distinct_keys(n_pix, stream_state(args.seed, 5, level))
    e = standardize(pmj_estimates(keys, level, tab, 4, ntab, h_train))
    perm = np.arange(n_pix)
    before = rho(e, t, w)
    swap_optimize(e, perm, t, w, args.swaps * n_pix, stream_state(args.seed, 6, level))
    after = rho(e, t, w)
    keys = keys[perm]
    est = pmj_estimates(keys, level, tab, 4, ntab, h_test)
    shuffled = est[np.argsort(distinct_keys(n_pix, stream_state(args.seed, 10, level)))]
    report = {f"test_{level}": (rho(standardize(shuffled), t, w), rho(standardize(est), t, w))}
    return keys, before, after, report


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--tile", type=int, default=64, help="tile side T, a power of two (64)")
    ap.add_argument("--integrands", type=int, default=1024, help="test integrands M (1024)")
    ap.add_argument("--swaps", type=int, default=300, help="candidate swaps per pixel (300)")
    ap.add_argument("--sweeps", type=int, default=20, help="at most this many rank sweeps per bit (20)")
    ap.add_argument("--optimize-ranks", action="store_true",
                    help="optimize the ranks for the smaller prefixes (biased, see above)")
    ap.add_argument("-o", "--output", default=TABLE_PATH)
    args = ap.parse_args(argv)
    t = args.tile
    if t < 16 or t & (t - 1):
        ap.error(f"--tile must be a power of two >= 16, got {t}")
    if args.integrands < 8 or args.swaps < 0 or args.sweeps < 0:
        ap.error("--integrands must be >= 8, --swaps and --sweeps >= 0")
    t0 = time.perf_counter()
    w = kernel()
    h_train = heavisides(args.integrands, stream_state(args.seed, 7))
    h_test = heavisides(args.integrands, stream_state(args.seed, 8))
    sob = np.ascontiguousarray(sobol_byte_tables()[:2]).ravel().astype(np.uint32)
    pmj_seed = int(args.seed)
    ntab = PMJ02_TABLES
    tab16 = pmj02_tables(4, pmj_seed, ntab)
    tab = np.ascontiguousarray(tab16).ravel()
    out = {"tile": np.int64(t), "optimize_ranks": np.int64(args.optimize_ranks),
           "levels": np.array(LEVELS, np.int64), "seed": np.int64(args.seed),
           "integrands": np.int64(args.integrands), "swaps_per_pixel": np.int64(args.swaps),
           "sigma": np.float64(SIGMA), "radius": np.int64(RADIUS),
           "pmj02_seed": np.int64(pmj_seed), "pmj02_tables": np.int64(ntab),
           "pmj02_crc": np.int64(pmj02_prefix_crc(tab16))}
    sk, sr, pk = [], [], []
    rho_rows = []
    for level in LEVELS:
        ts = time.perf_counter()
        keys, ranks, before, after, rep = optimize_sobol(level, t, h_train, h_test, w, args, sob)
        sk.append(keys.reshape(t, t))
        sr.append(ranks.astype(np.uint8).reshape(t, t))
        print(f"sobol-bluenoise N={level}: rho {before:+.4f} -> {after:+.4f}; held-out/training "
              + ", ".join(f"{k}: {a:+.4f} -> {b:+.4f}" for k, (a, b) in rep.items())
              + f"  ({time.perf_counter() - ts:.1f} s)", flush=True)
        rho_rows.append(("sobol", level, before, after, rep[f"test_{level}"][1]))
        ts = time.perf_counter()
        keys, before, after, rep = optimize_pmj(level, t, h_train, h_test, w, args, tab, ntab)
        pk.append(keys.reshape(t, t))
        print(f"pmj02-bluenoise N={level}: rho {before:+.4f} -> {after:+.4f}; held-out "
              + ", ".join(f"{k}: {a:+.4f} -> {b:+.4f}" for k, (a, b) in rep.items())
              + f"  ({time.perf_counter() - ts:.1f} s)", flush=True)
        rho_rows.append(("pmj02", level, before, after, rep[f"test_{level}"][1]))
    out["sobol_keys"] = np.stack(sk).astype(np.uint32)
    out["sobol_ranks"] = np.stack(sr).astype(np.uint8)
    out["pmj02_keys"] = np.stack(pk).astype(np.uint32)
    out["rho_sobol"] = np.array([[r[2], r[3], r[4]] for r in rho_rows if r[0] == "sobol"])
    out["rho_pmj02"] = np.array([[r[2], r[3], r[4]] for r in rho_rows if r[0] == "pmj02"])
    seconds = time.perf_counter() - t0
    out["seconds"] = np.float64(seconds)
    os.makedirs(os.path.dirname(os.path.abspath(args.output)), exist_ok=True)
    tmp = args.output + ".tmp.npz"
    np.savez_compressed(tmp, **out)
    os.replace(tmp, args.output)
    print(f"wrote {args.output} in {seconds:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
