"""Sampler library: the sequences and randomizations of the course, as Numba code.

The renderer uses :func:`make_context` and the kernels :func:`pixel_sample_index`,
:func:`sample_value` and :func:`hashed_uniform`; Python, the CLI and the viewer
use :func:`points` and :func:`samplers`, which run the same kernels.
"""
from .context import SamplerContext
from .registry import make_context
from .kernel import pixel_sample_index, sample_value, hashed_uniform
from .points import points, samplers

__all__ = ["SamplerContext", "make_context", "pixel_sample_index", "sample_value", "hashed_uniform",
           "points", "samplers"]
