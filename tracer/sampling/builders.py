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
    elif name in ("stratified", "cmj"):
        from .stratified import most_square_factors
        if n >= 1 << 21:
            raise ValueError(f"sampler {name!r} supports n < 2^21 samples per pixel, got {n}")
        ip[C.IP_A], ip[C.IP_B] = most_square_factors(n)
    elif name == "latin-hypercube":
        if n >= 1 << 21:
            raise ValueError(f"sampler {name!r} supports n < 2^21 samples per pixel, got {n}")
    elif name == "lattice":
        from .lattice import LATTICE_MAX_DIMS, fibonacci_index, korobov_vector
        vector = opts.pop("vector", "korobov")
        if vector == "korobov":
            ip[C.IP_A] = 0
            ip[C.IP_TU_AUX] = add_tu(korobov_vector(LATTICE_MAX_DIMS).astype(np.uint32))
        elif vector == "fibonacci":
            fk = fibonacci_index(n) if n else None
            if fk is None or n < 2:
                raise ValueError(f"lattice vector='fibonacci' needs n = a Fibonacci number >= 2 "
                                 f"(2, 3, 5, 8, 13, ..., 987, ...), got n={n}")
            ip[C.IP_A] = 1
            ip[C.IP_N] = n
            g = fk[1]
            ip[C.IP_TU_AUX] = add_tu(np.array([1] + [pow(g, j, n) for j in range(1, LATTICE_MAX_DIMS)],
                                              dtype=np.uint64).astype(np.uint32))
        else:
            raise ValueError(f"unknown lattice vector {vector!r}; valid: korobov, fibonacci")
    elif name == "padded":
        from .sobol_matrices import sobol_byte_tables
        ip[C.IP_TU_SOBOL_BYTES] = add_tu(sobol_byte_tables()[:2])
    elif name == "zsobol":
        import itertools
        from .sobol_matrices import sobol_byte_tables
        if n & (n - 1):
            raise ValueError(f"zsobol needs n (samples per pixel) to be a power of two, got {n}")
        log2spp = n.bit_length() - 1
        res = 1
        while res < max(width, height):
            res *= 2
        log2res = res.bit_length() - 1
        if 2 * log2res + log2spp > 32:
            raise ValueError(f"zsobol: {width}x{height} pixels x {n} spp needs more than 32 index bits")
        ip[C.IP_A] = log2spp
        ip[C.IP_B] = log2res + (log2spp + 1) // 2
        ip[C.IP_N] = 0      # indices are image-wide Morton indices; j < n is checked on entry
        ip[C.IP_TU_SOBOL_BYTES] = add_tu(sobol_byte_tables()[:2])
        ip[C.IP_TU_AUX] = add_tu(np.array(list(itertools.permutations(range(4))), dtype=np.uint32))
    elif name == "pmj02":
        from .pmj02 import PMJ02_MAX_N, PMJ02_TABLES, pmj02_tables
        if n > PMJ02_MAX_N:
            raise ValueError(f"pmj02 supports n <= {PMJ02_MAX_N} samples per pixel, got {n}")
        log2n = max(0, (n - 1).bit_length())
        ip[C.IP_A] = log2n
        ip[C.IP_B] = PMJ02_TABLES
        ip[C.IP_TU_AUX] = add_tu(pmj02_tables(log2n, seed))
