"""Dimension layout: which dimension of the sample vector each random decision
of a path consumes.

A path is one point of a high-dimensional sample (the lecture's "use in path
tracing" slides): the camera takes the first dimensions, then every bounce k
(k = 1, 2, ... is the k-th scattering vertex) takes a fixed block of consecutive
dimensions.  Only what the scene needs is allocated:

=====================  ===================================================
``pixel.x, pixel.y``   position inside the pixel (always)
``lens.u, lens.v``     thin-lens aperture, only if aperture_radius > 0
``time``               only if the camera has a shutter interval
``bounceK.light.u/v``  next-event estimation with an area or wide sun light
``bounceK.bsdf.u/v``   direction sampling (always)
``bounceK.light.choice``  next-event estimation with more than one light
``bounceK.component``  only if some material mixes several lobes
``bounceK.rr``         Russian roulette, only for K >= rr_start_depth
=====================  ===================================================

The 2-D pairs of a bounce come first, the one-number choices after them (see
``block_names``).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# Slots of the int64 array the kernel reads.
LY_BASE = 0        # dimensions of the camera (pixel, lens, time): bounce 1 starts there
LY_LENS = 1        # first lens dimension (-1: pinhole)
LY_TIME = 2        # time dimension (-1: no shutter)
LY_BLOCK = 3       # dimensions of a bounce's block without rr (rr, where played, is the slot after it)
LY_CHOICE = 4      # light choice within the block (-1: none)
LY_LIGHT = 5       # light u, v within the block (-1: none)
LY_COMP = 6        # component choice within the block (-1: none)
LY_BSDF = 7        # BSDF u, v within the block
LY_RR_START = 8    # first bounce that plays Russian roulette (0: off)
LY_SIZE = 9
# The pixel position is always the first two dimensions of a path.
DIM_PIXEL_X, DIM_PIXEL_Y = 0, 1


@dataclass(frozen=True)
class DimensionLayout:
    lens: bool
    time: bool
    light_choice: bool
    light_uv: bool
    component: bool
    rr_start: int          # 0 = Russian roulette off

    @property
    def base_names(self):
        names = ["pixel.x", "pixel.y"]
        if self.lens:
            names += ["lens.u", "lens.v"]
        if self.time:
            names.append("time")
        return names

    @property
    def block_names(self):
        """Names of a bounce's block, without the ``bounceK.`` prefix and without rr."""
        names = []
        if self.light_uv:
            names += ["light.u", "light.v"]
        names += ["bsdf.u", "bsdf.v"]
        # The one-number choices after the 2-D pairs: a choice in front of them would put
        # every pair astride two of a pair-padded sampler's 2-D sets (pmj02, padded,
        # blue noise): on the Cornell box with two light triangles, pmj02's RMSE at
        # 256 spp was 0.00396 with the choice first, 0.00331 with no choice (issue 12).
        if self.light_choice:
            names.append("light.choice")
        if self.component:
            names.append("component")
        return names

    def bounce_base(self, k: int) -> int:
        """First dimension of bounce k (k >= 1)."""
        rr = max(0, k - self.rr_start) if self.rr_start > 0 else 0
        return len(self.base_names) + (k - 1) * len(self.block_names) + rr

    def names(self, bounces: int) -> list:
        """Names of every dimension up to and including bounce ``bounces``."""
        out = list(self.base_names)
        for k in range(1, bounces + 1):
            out += [f"bounce{k}.{n}" for n in self.block_names]
            if self.rr_start > 0 and k >= self.rr_start:
                out.append(f"bounce{k}.rr")
        return out

    def name(self, dim: int) -> str:
        """Name of dimension ``dim``."""
        k = 1
        while self.bounce_base(k + 1) <= dim:
            k += 1
        if dim < len(self.base_names):
            return self.base_names[dim]
        return self.names(k)[dim]

    def describe(self, dim: int) -> str:
        """Human label, e.g. "bounce 2 · BSDF u"."""
        n = self.name(dim)
        if not n.startswith("bounce"):
            return n.replace(".", " ")
        head, rest = n.split(".", 1)
        pretty = {"bsdf.u": "BSDF u", "bsdf.v": "BSDF v", "rr": "Russian roulette", "component": "component",
                  "light.choice": "light choice", "light.u": "light u", "light.v": "light v"}[rest]
        return f"bounce {head[6:]} · {pretty}"

    def as_array(self) -> np.ndarray:
        a = np.full(LY_SIZE, -1, dtype=np.int64)
        base = self.base_names
        a[LY_BASE] = len(base)
        a[LY_LENS] = base.index("lens.u") if self.lens else -1
        a[LY_TIME] = base.index("time") if self.time else -1
        block = self.block_names
        a[LY_BLOCK] = len(block)
        a[LY_CHOICE] = block.index("light.choice") if self.light_choice else -1
        a[LY_LIGHT] = block.index("light.u") if self.light_uv else -1
        a[LY_COMP] = block.index("component") if self.component else -1
        a[LY_BSDF] = block.index("bsdf.u")
        a[LY_RR_START] = self.rr_start
        return a
