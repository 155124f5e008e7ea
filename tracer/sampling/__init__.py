"""Sampler library: the sequences and randomizations of the course, as Numba code."""
from .context import SamplerContext
from .registry import make_context
from .kernel import pixel_sample_index, sample_value, hashed_uniform

__all__ = ["SamplerContext", "make_context", "pixel_sample_index", "sample_value", "hashed_uniform"]
