"""Sampler names, validation and context construction (STUB: `random` only)."""
import numpy as np

from .context import SamplerContext, IP_USER, IP_SEED, IP_N, IP_WIDTH, IP_HEIGHT, IP_MAX_DIMS, IP_MAPPING


def make_context(sampler="random", randomize=None, *, mapping="per-pixel", seed=0, n=0,
                 width=1, height=1, **options):
    if seed < 0:
        raise ValueError(f"seed must be >= 0, got {seed}")
    ip = np.zeros(IP_USER, dtype=np.int64)
    ip[IP_SEED] = seed
    ip[IP_N] = n
    ip[IP_WIDTH] = width
    ip[IP_HEIGHT] = height
    ip[IP_MAX_DIMS] = 1 << 30
    ip[IP_MAPPING] = 0 if mapping == "per-pixel" else 1
    return SamplerContext(name=sampler, randomize=randomize or "none", mapping=mapping, ip=ip,
                          tu=np.zeros(1, np.uint32), tf=np.zeros(1, np.float64),
                          max_dims=1 << 30, is_set=False, n=n, options=options)
