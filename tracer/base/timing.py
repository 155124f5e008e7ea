"""Timing helper shared by the benchmarks."""
import time


def best_of(fn, repeat):
    """Best wall time of ``repeat`` calls of ``fn`` after one untimed warm-up call."""
    fn()
    best = float("inf")
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best
