"""The first primes (Halton/Hammersley bases), computed by a sieve at first use."""
import numpy as np

HALTON_MAX_DIMS = 1000
_primes = None


def first_primes(count: int = HALTON_MAX_DIMS) -> np.ndarray:
    """The first ``count`` primes as uint32 (2, 3, 5, ..., 7919 for count = 1000)."""
    global _primes
    if _primes is None or len(_primes) < count:
        limit = 16
        while True:
            sieve = np.ones(limit, dtype=bool)
            sieve[:2] = False
            for p in range(2, int(limit ** 0.5) + 1):
                if sieve[p]:
                    sieve[p * p::p] = False
            ps = np.nonzero(sieve)[0]
            if len(ps) >= count:
                break
            limit *= 2
        _primes = ps[:count].astype(np.uint32)
    return _primes[:count]
