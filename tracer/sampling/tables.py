"""What a sampler module's ``build(cfg, tables)`` receives (Python, no Numba).

``cfg`` (:class:`BuildConfig`) is the validated configuration; ``tables``
(:class:`TableWriter`) collects the sampler's parameters and tables, which
:func:`tracer.sampling.registry.make_context` flattens into the (ip, tu, tf)
arrays every Numba entry receives (see ``docs/samplers-api.md``).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import context as C


@dataclass
class BuildConfig:
    """A validated sampler configuration.

    Attributes
    ----------
    name, randomize, mapping : str
        Sampler, randomization (resolved to the default) and mapping.
    rand_id : int
        ``randomize``'s id (what ``ip[IP_RANDOMIZE]`` holds).
    seed : int
        User seed, 0 <= seed < 2^63.
    n : int
        Set size (samples per pixel); 0 for a sequence used without one.
    width, height : int
        Image size in pixels (1 x 1 for plain point generation).
    options : dict
        Sampler-specific keyword options: ``build`` pops those it understands;
        any left over is reported as unknown.
    """

    name: str
    randomize: str
    rand_id: int
    mapping: str
    seed: int
    n: int
    width: int
    height: int
    options: dict = field(default_factory=dict)


class TableWriter:
    """Parameters (``ip``, int64 slots of :mod:`tracer.sampling.context`) and
    tables (``tu`` uint32, ``tf`` float64) of one sampler configuration."""

    def __init__(self):
        self.ip = np.zeros(C.IP_SIZE, dtype=np.int64)
        # False: this configuration's sample index is j itself, so the kernels
        # skip the module's ``sample_index`` (e.g. Sobol' outside the global mapping).
        self.custom_index = True
        self._tu = []
        self._tu_len = 0
        self._tf = [np.zeros(1, np.float64)]
        self._tf_len = 1
        # One-line notes about the configuration (e.g. a blue-noise sampler beyond the spp its
        # tiles were optimized for): SamplerContext.warnings, RenderResult.warnings, the CLI's
        # "warning: ..." lines.
        self.warnings = []

    def add_u32(self, arr) -> int:
        """Append a uint32 table (flattened, C order); returns its offset in ``tu``."""
        a = np.ascontiguousarray(arr, dtype=np.uint32).ravel()
        off = self._tu_len
        self._tu.append(a)
        self._tu_len += a.size
        return off

    def add_f64(self, arr) -> int:
        """Append a float64 table (flattened, C order); returns its offset in ``tf``."""
        a = np.ascontiguousarray(arr, dtype=np.float64).ravel()
        off = self._tf_len
        self._tf.append(a)
        self._tf_len += a.size
        return off

    def arrays(self):
        """(ip, tu, tf), contiguous; tu and tf never empty."""
        tu = np.concatenate(self._tu) if self._tu_len else np.zeros(1, np.uint32)
        return self.ip, tu, np.concatenate(self._tf)
