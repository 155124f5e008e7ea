"""A new kernel cache that starts with this test session's compiled ``tracer`` kernels, for
tests of a fresh cache folder that must not spend minutes compiling what the session has."""
import os


def seed_keyed_folder(base):
    """``base/<fingerprint>`` holding a copy of the ``tracer`` kernels of the cache this
    process uses (``tracer.base.kernel_bundle``, as a cluster client hands them to a worker:
    the package's folders and generated entries, no lock or stamp files).  Returns the folder
    (created; empty when this process's cache holds none, e.g. a user's own NUMBA_CACHE_DIR)."""
    from numba.core import config

    from tracer.base import jit_cache, kernel_bundle
    keyed = os.path.join(str(base), jit_cache.source_fingerprint())
    os.makedirs(keyed, exist_ok=True)
    data = kernel_bundle.pack(config.CACHE_DIR) if config.CACHE_DIR and os.path.isdir(config.CACHE_DIR) else None
    if data is not None:
        kernel_bundle.unpack(data, keyed)
    return keyed
