"""Per-sampler table construction for :func:`make_context` (Python, runs once per context)."""
from __future__ import annotations

import numpy as np

from . import context as C


def build(spec, rand, mapping, seed, n, width, height, opts, ip, add_tu, tf_parts):
    """Fill the sampler-specific ``ip`` slots and append its tables; pops the
    options it understands from ``opts``."""
    name = spec.name
    if name == "sobol":
        from .sobol_matrices import sobol_matrices
        from .sobol import global_inverse_columns
        from .sobol_matrices import sobol_byte_tables
        mats = sobol_matrices()
        ip[C.IP_TU_SOBOL] = add_tu(mats)
        ip[C.IP_TU_SOBOL_BYTES] = add_tu(sobol_byte_tables())
        if mapping == "global":
            m = 0
            while (1 << m) < max(width, height):
                m += 1
            if m > 16:
                raise ValueError(f"global Sobol' mapping supports images up to 65536 pixels wide, got {width}x{height}")
            ip[C.IP_A] = m
            if m > 0:
                ip[C.IP_TU_AUX] = add_tu(global_inverse_columns(mats, m))
            if n and (n - 1) >> (32 - 2 * m):
                raise ValueError(f"global Sobol' mapping on a {width}x{height} image supports at most "
                                 f"{1 << (32 - 2 * m)} samples per pixel (indices < 2^32), got {n}")
    elif name in ("halton", "hammersley"):
        from .primes import first_primes
        ip[C.IP_TU_PRIMES] = add_tu(first_primes())
        if mapping == "global":
            from .halton import halton_global_params
            e2, e3, stride, inv2, inv3 = halton_global_params(width, height)
            ip[C.IP_A], ip[C.IP_B], ip[C.IP_C], ip[C.IP_D], ip[C.IP_E] = e2, e3, stride, inv2, inv3
