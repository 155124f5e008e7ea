"""R2: the Kronecker (additive recurrence) sequence of the plastic number, as a
Sampling Lab plug-in sampler.

Point i of a Kronecker sequence is frac(i · alpha) for an irrational vector
alpha (Weyl 1916; Niederreiter 1992, §5).  Roberts (2018, "The Unreasonable
Effectiveness of Quasirandom Sequences") takes alpha = (1/g, 1/g^2) with g the
plastic number, the real root of x^3 = x + 1 (g = 1.3247179572...), which gives
one of the most evenly spread 2-D sequences known ("R2").  Here every pair of
dimensions (2p, 2p+1) is R2; pairs are decorrelated by independent
Cranley-Patterson shifts (the default randomization) keyed by the pixel, the
pair and the seed.  Without randomization every pair is the same R2 sequence.

Everything is exact integer arithmetic: alpha is stored as 64-bit fixed-point
fractions (computed once, in ``build``, from the plastic number with Python's
integers), and frac(i · alpha + shift) is (i · a + s) mod 2^64, the wrapping
product of two uint64 -- no rounding error grows with i.

Use it with ``python -m tracer render --sampler-module docs/examples/r2_sampler.py
--sampler r2`` or ``tracer.register_sampler("docs/examples/r2_sampler.py")``;
the tutorial is docs/samplers-api.md.
"""
import numpy as np
from numba import njit

# The catalogue entry: literals only (it is read without importing this file).
INFO = dict(
    name="r2", kind="sequence",
    randomizations=("cranley-patterson", "none"), default="cranley-patterson",
    mappings=("per-pixel",), max_dims=1 << 16, max_index=1 << 64,
    summary="R2 Kronecker sequence (Roberts 2018): frac(i/g, i/g^2), g the plastic number, per pair of dims",
    padding="pairs (2p, 2p+1): the same R2 sequence with an independent Cranley-Patterson shift per pair",
    label="R2 (Kronecker)", description="Additive recurrence with the plastic number (plug-in example)",
    reference="Roberts 2018, The Unreasonable Effectiveness of Quasirandom Sequences",
)

RAND_NONE = 0          # the catalogue's id of "none" (ip[1] holds the randomization id)
IP_RANDOMIZE = 1
IP_SEED = 3
IP_ALPHA = 13          # offset of the 2 x (hi, lo) uint32 words of alpha in tu (a sampler parameter slot)


def plastic_alpha_fixed_point(bits=64):
    """(floor(2^bits / g), floor(2^bits / g^2)) for the plastic number g, exactly.

    g is found by bisection on integers: G = floor(g · 2^P) is the largest
    integer with G^3 <= G · 2^(2P) + 2^(3P) (i.e. (G/2^P)^3 <= G/2^P + 1)."""
    p = bits + 16
    lo, hi = 1 << p, 2 << p
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if mid ** 3 <= mid * (1 << (2 * p)) + (1 << (3 * p)):
            lo = mid
        else:
            hi = mid
    g = lo                                    # g · 2^p, rounded down
    a1 = (1 << (bits + p)) // g               # 2^bits / g
    a2 = (1 << (bits + 2 * p)) // (g * g)     # 2^bits / g^2
    return a1 % (1 << bits), a2 % (1 << bits)


def build(cfg, tables):
    """Store alpha as 64-bit fixed point (two uint32 words each)."""
    a1, a2 = plastic_alpha_fixed_point()
    words = [a1 >> 32, a1 & 0xFFFFFFFF, a2 >> 32, a2 & 0xFFFFFFFF]
    tables.ip[IP_ALPHA] = tables.add_u32(np.array(words, dtype=np.uint32))
    tables.custom_index = False


@njit(cache=True, nogil=True, inline="always")
def _splitmix64(x):
    x = (x + np.uint64(0x9E3779B97F4A7C15))
    x = (x ^ (x >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    x = (x ^ (x >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return x ^ (x >> np.uint64(31))


@njit(cache=True, nogil=True)
def value(ip, tu, tf, px, py, index, dim, key):
    off = ip[IP_ALPHA] + 2 * (dim & 1)
    a = (np.uint64(tu[off]) << np.uint64(32)) | np.uint64(tu[off + 1])
    x = np.uint64(index) * a                                   # frac(i · alpha), 64-bit fixed point
    if ip[IP_RANDOMIZE] != RAND_NONE:
        pair = np.uint64(dim >> 1)
        x += _splitmix64(key ^ _splitmix64(pair * np.uint64(2) + np.uint64(dim & 1)))   # shift mod 1
    u = np.float64(x >> np.uint64(11)) * (1.0 / 9007199254740992.0)
    return min(u, 0.99999994039535522)                         # < 1 also in float32
