"""Sampler library: the sequences and randomizations of the course, as Numba code.

The renderer uses :func:`make_context` and the kernels :func:`pixel_sample_index`,
:func:`sample_value` and :func:`hashed_uniform`; Python, the CLI and the viewer
use :func:`points` and :func:`samplers`, which run the same kernels.  Plug-in
samplers are added with :func:`register_sampler`.  Names are imported lazily:
``tracer.sampling.catalogue`` alone never imports Numba.

Layers, bottom to top (``tests/test_import_graph.py``): the contract
(``catalogue``, ``context``: the ip slots, ``tables``, ``sampler_text``,
``entries``, ``dispatch``, ``hashing``); the constructions (every other module:
``sobol``, ``owen``, ``pmj02``, ..., ``kernel``, ``block``, the built-ins in
``samplers/``); the configuration (``sampler_modules`` -> ``registry``:
``make_context`` and ``SamplerContext`` -> ``points`` -> ``plugins``); the tools
(this module, ``bench``, ``sampler_docs``).  May import: ``tracer.base`` only.
"""
_LAZY = {
    "SamplerContext": ".registry", "make_context": ".registry", "check_sample_count": ".registry",
    "pixel_sample_index": ".kernel", "sample_value": ".kernel", "hashed_uniform": ".kernel",
    "points": ".points", "samplers": ".catalogue", "register_sampler": ".plugins",
    "t_value": ".net_quality", "p_alpha": ".net_quality",
}


def __getattr__(name):
    mod = _LAZY.get(name)
    if mod is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    import importlib
    value = getattr(importlib.import_module(mod, __name__), name)
    globals()[name] = value
    return value


__all__ = sorted(_LAZY)


import sys as _sys


class _Package(_sys.modules[__name__].__class__):
    """Keeps ``points`` and ``samplers`` the functions: importing the submodule
    ``.points`` (or the package ``.samplers`` of the sampler modules) makes the
    import system set the package attribute of that name to the module.  The
    modules stay reachable through ``sys.modules`` / ``import``."""

    def __setattr__(self, name, value):
        if name in ("points", "samplers") and getattr(value, "__name__", None) == f"{__name__}.{name}":
            if name == "points":
                from .points import points as value
            else:
                from .catalogue import samplers as value
        super().__setattr__(name, value)


_sys.modules[__name__].__class__ = _Package
