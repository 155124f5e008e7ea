"""Base: what every layer of the tracer may use.

``labels``          the one sampler label format ``name{key=value}:randomize``
``jit_cache``       where Numba keeps compiled kernels (a fingerprint of all sources)
``compile_notice``  the one-line notice before a first compile
``timing``          best-of timings for the benchmarks
``imageio``         EXR and PNG files
``discrepancies``   discrepancy of a point set (``tracer.discrepancy``)
``version``         ``__version__``
``errors``          ``CLIError``, the user error that is not a ValueError

May import: nothing else of the tracer (numpy and the standard library only).
"""
