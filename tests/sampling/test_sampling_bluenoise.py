"""Blue-noise screen-space samplers (sobol-bluenoise, pmj02-bluenoise), padded-pmj02 and
pmj02 beyond 16384 points (issue 11, items 4 and 5).

Exact checks: every power-of-two prefix of every pair of every pixel is a (0, m, 2)-net
(each elementary interval of area 2^-m holds exactly one point); pmj02 tables of 2^15
points extend the 2^14 ones.  Blue noise: the Gaussian-weighted correlation of
neighbouring pixels' errors over held-out Heaviside integrands (computed here with
numpy, independently of scripts/optimize_bluenoise_keys.py) is clearly negative for
the shipped key tiles and about 0 for random keys.
"""
import importlib

import numpy as np
import pytest

from tracer.sampling.catalogue import RANDOMIZATION_IDS, read_entry
from tracer.sampling.context import IP_DECORRELATE, IP_MAX_DIMS, IP_N, IP_RANDOMIZE, IP_SEED, IP_TU_AUX, IP_TU_AUX2
from tracer.sampling.hashing import pixel_hash
from tracer.sampling.tables import BuildConfig, TableWriter

NAMES = ("sobol-bluenoise", "pmj02-bluenoise", "padded-pmj02")


def _module(name):
    return importlib.import_module("tracer.sampling.samplers." + name.replace("-", "_"))


def _context(name, n, seed=0, randomize=None, decorrelate=True):
    mod = _module(name)
    r = randomize or mod.INFO.default
    cfg = BuildConfig(name=name, randomize=r, rand_id=RANDOMIZATION_IDS[r], mapping="per-pixel", seed=seed,
                      n=n, width=64, height=64, options={})
    tw = TableWriter()
    tw.ip[IP_SEED] = seed
    tw.ip[IP_N] = n
    tw.ip[IP_RANDOMIZE] = cfg.rand_id
    tw.ip[IP_MAX_DIMS] = mod.INFO.max_dims
    tw.ip[IP_DECORRELATE] = 1 if decorrelate else 0
    mod.build(cfg, tw)
    return mod, tw.arrays()


def _points(mod, arrays, px, py, n, dims, seed=0):
    ip, tu, tf = arrays
    key = np.uint64(pixel_hash(np.uint64(seed), px, py))
    out = np.empty((n, len(dims)))
    for i in range(n):
        for c, d in enumerate(dims):
            out[i, c] = mod.value(ip, tu, tf, px, py, np.uint64(i), d, key)
    return out


def _is_net(pts, m):
    """Exactly one point in every elementary interval 2^-a x 2^-(m-a) (values are k / 2^32)."""
    v = np.floor(np.asarray(pts) * 4294967296.0).astype(np.uint64)
    for a in range(m + 1):
        cx = (v[:, 0] >> np.uint64(32 - a)) if a else np.zeros(len(v), np.uint64)
        cy = (v[:, 1] >> np.uint64(32 - (m - a))) if m - a else np.zeros(len(v), np.uint64)
        cells = cy * np.uint64(1 << a) + cx
        if np.unique(cells).size != 1 << m:
            return False
    return True


def test_catalogue_entries_parse():
    sids = {}
    for name in NAMES:
        mod = _module(name)
        e = read_entry(mod.__file__)
        assert e.name == name and e.kind == "set" and "per-pixel" in e.mappings
        sids[name] = e.sid
    assert sids == {"sobol-bluenoise": 18, "pmj02-bluenoise": 19, "padded-pmj02": 20}


@pytest.mark.parametrize("name,n", [("sobol-bluenoise", 64), ("sobol-bluenoise", 4),
                                    ("pmj02-bluenoise", 64), ("pmj02-bluenoise", 16),
                                    ("padded-pmj02", 64)])
def test_power_of_two_prefixes_are_nets(name, n):
    from tracer import points
    m_max = n.bit_length() - 1
    for seed in (0, 7):
        for px, py in ((0, 0), (13, 50), (1000, 3)):
            pts = points(name, n, 76, seed=seed, pixel=(px, py), width=1024, height=64)
            assert np.all((pts >= 0) & (pts < 1)) and np.all(pts.astype(np.float32) < 1)
            for pair in (0, 1, 3, 37):
                for m in range(m_max + 1):
                    assert _is_net(pts[: 1 << m, 2 * pair: 2 * pair + 2], m), (name, seed, px, py, pair, m)


@pytest.mark.parametrize("name", NAMES)
def test_points_equal_the_module_values(name):
    from tracer import points
    mod, arrays = _context(name, 8, seed=5)
    for px, py in ((0, 0), (70, 3)):
        assert np.array_equal(points(name, 8, 10, seed=5, pixel=(px, py), width=80, height=8),
                              _points(mod, arrays, px, py, 8, tuple(range(10)), seed=5))


def test_pairs_read_distinct_keys_and_seeds_move_the_tile():
    """Pairs p < T^2 of one pixel read distinct tile entries (an odd stride on Z_{T^2});
    decorrelate=False gives every pixel the same points."""
    from tracer import points
    from tracer.sampling.bluenoise import load_tables, shift_base, shift_stride
    t = int(load_tables()["tile"])
    offsets = (shift_base(3, t) + np.arange(t * t) * shift_stride(t)) % (t * t)
    assert np.unique(offsets).size == t * t
    a = points("sobol-bluenoise", 4, 8, seed=3, pixel=(2, 1), width=8, height=8, decorrelate=False)
    b = points("sobol-bluenoise", 4, 8, seed=3, pixel=(7, 5), width=8, height=8, decorrelate=False)
    c = points("sobol-bluenoise", 4, 8, seed=3, pixel=(7, 5), width=8, height=8)
    assert np.array_equal(a, b) and not np.array_equal(b, c)


@pytest.mark.parametrize("randomize", ["owen", "owen-exact", "digit-shift"])
def test_padded_pmj02_pairs_stratified_and_decorrelated(randomize):
    n = 256
    mod, arrays = _context("padded-pmj02", n, 3, randomize)
    pts = _points(mod, arrays, 5, 9, n, tuple(range(8)), 3)
    for pair in range(4):
        for k in range(5):                              # 4^k prefixes: every (0, 2k, 2) shape
            assert _is_net(pts[: 4 ** k, 2 * pair: 2 * pair + 2], 2 * k)
    # different pairs are different orderings/scrambles: cross-pair correlation within
    # 5 standard errors of 0 (1/sqrt(n) for independent uniform coordinates)
    for a, b in ((0, 2), (1, 3), (0, 5), (2, 6)):
        r = np.corrcoef(pts[:, a], pts[:, b])[0, 1]
        assert abs(r) < 5 / np.sqrt(n), (a, b, r)
    assert not np.array_equal(np.argsort(pts[:16, 0]), np.argsort(pts[:16, 2]))


def test_sizes_beyond_the_limit_are_refused():
    for name in ("pmj02-bluenoise", "padded-pmj02"):
        with pytest.raises(ValueError, match=name):
            _context(name, 65537)


# ----------------------------------------------------------------------- blue noise
SIGMA, RADIUS = 2.1, 6


def _heavisides(m, rng):
    ang = rng.uniform(0, 2 * np.pi, m)
    c = rng.uniform(0, 1, (m, 2))
    nrm = np.stack([np.cos(ang), np.sin(ang)], 1)
    return nrm, np.sum(nrm * c, 1)


def _tile_errors(mod, arrays, tile, n, h, pair=0):
    nrm, off = h
    est = np.zeros((tile, tile, len(off)))
    for y in range(tile):
        for x in range(tile):
            p = _points(mod, arrays, x, y, n, (2 * pair, 2 * pair + 1))
            est[y, x] = np.mean(p @ nrm.T > off, axis=0)
    e = est - est.mean(axis=(0, 1))
    sd = e.std(axis=(0, 1))
    return e[:, :, sd > 0] / sd[sd > 0]


def _rho(e):
    """sum_p sum_{d != 0} w(d) <e_p, e_{p+d}> / (W sum_p |e_p|^2) on the torus, w = exp(-|d|^2/sigma^2)."""
    num = 0.0
    wsum = 0.0
    for dy in range(-RADIUS, RADIUS + 1):
        for dx in range(-RADIUS, RADIUS + 1):
            if dx == 0 and dy == 0:
                continue
            w = np.exp(-(dx * dx + dy * dy) / SIGMA ** 2)
            num += w * np.sum(e * np.roll(e, (dy, dx), axis=(0, 1)))
            wsum += w
    return num / (wsum * np.sum(e * e))


@pytest.mark.parametrize("name,n", [("sobol-bluenoise", 1), ("sobol-bluenoise", 4), ("pmj02-bluenoise", 1),
                                    ("pmj02-bluenoise", 4)])
@pytest.mark.parametrize("randomize,bound", [("none", -0.02), ("owen", -0.012)])
def test_key_tiles_make_neighbouring_errors_anticorrelated(name, n, randomize, bound):
    from tracer.sampling.bluenoise import load_tables
    tile = int(load_tables()["tile"])
    rng = np.random.default_rng(20260515)          # held-out integrands, not the optimizer's
    h = _heavisides(48, rng)
    mod, arrays = _context(name, n, seed=11, randomize=randomize)
    rho_opt = _rho(_tile_errors(mod, arrays, tile, n, h, pair=2))
    ip, tu, tf = arrays
    tu = tu.copy()
    tu[ip[IP_TU_AUX]: ip[IP_TU_AUX] + tile * tile] = rng.integers(0, 1 << 32, tile * tile, dtype=np.uint64)
    rho_rand = _rho(_tile_errors(mod, (ip, tu, tf), tile, n, h, pair=2))
    # Random keys: independent pixels, rho = 0 up to sampling noise (about 0.002 for
    # 4096 pixels x 48 integrands); the theoretical minimum is about -1/W = -0.072.
    # The extra per-seed scramble of 'owen' keeps about 70% of the anticorrelation.
    assert abs(rho_rand) < 0.008, rho_rand
    assert rho_opt < bound, rho_opt


# ----------------------------------------------------------------------- pmj02 > 16384
def test_pmj02_tables_beyond_16384_extend_the_smaller_ones():
    from tracer.sampling.pmj02 import PMJ02_MAX_N, pmj02_tables
    assert PMJ02_MAX_N == 1 << 16
    big = pmj02_tables(15, 5, 1)[0]
    small = pmj02_tables(14, 5, 1)[0]
    assert np.array_equal(big[: 1 << 14], small)       # values for n <= 16384 unchanged
    pts = big.astype(np.float64) / 4294967296.0
    assert _is_net(pts, 15) and _is_net(pts[: 1 << 14], 14) and _is_net(pts[: 1 << 13], 13)


def test_pmj02_limit_names_the_sampler():
    from tracer.sampling import make_context
    with pytest.raises(ValueError, match="pmj02"):
        make_context("pmj02", n=(1 << 16) + 1)
