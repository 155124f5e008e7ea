"""Dimension layout: which dimension of the sample vector each random decision
of a path consumes.

A path is one point of a high-dimensional sample (the lecture's "use in path
tracing" slides): the camera takes the first dimensions, then every bounce k
(k = 1, 2, ... is the k-th scattering vertex) takes a fixed span of consecutive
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
``camera.pad``,        padding: a span (the camera's, a bounce's) of odd
``bounceK.pad``        length ends with one unused dimension
=====================  ===================================================

**Every 2-D decision starts at an even dimension.**  The pair-padded samplers
(``pmj02``, ``padded``, ``padded-pmj02``, ``cmj``, ``stratified``, ``zsobol``,
the blue-noise ones; see ``tracer/sampling/SAMPLERS.md``) build their points in
2-D sets of dimensions (2p, 2p + 1); a (u, v) decision at (2p + 1, 2p + 2)
would take u and v from two independent sets, stratified in 1-D only.  So each
span lists its 2-D pairs first, then its one-number choices (light choice,
component, rr), and a span of odd length ends with a pad: the camera's span and
every bounce's span are even, and so is every bounce's first dimension.  A
bounce before ``rr_start`` and one from it on may have spans of different
lengths (rr adds a dimension: 4 and 6 for light, BSDF and rr; 6 and 6 with a
light choice as well), which :meth:`bounce_base` adds up (the kernel from the
two lengths, ``LY_SPAN`` and ``LY_SPAN_RR``).  No decision consumes a pad: the
kernel draws a later bounce's consumed dimensions only, and the camera and the
first bounces in one block with the pads between them (no slower: a call costs
more than a value); a pad is never recorded (``record_pixel``), and counts in
``dims_used`` only when a later dimension is used.  Before this rule (issue 26)
the Cornell box (``nee``, one light, roulette: bounces of 5) had bounce 2's
``light.u, light.v`` at dimensions 7, 8, and a shutter put bounce 1 astride;
with a shutter, pmj02's and padded's RMSE on it at 256 spp are 14 % lower now.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# Slots of the int64 array the kernel reads.
LY_BASE = 0        # first dimension of bounce 1: the camera's span (its decisions and a pad when odd)
LY_LENS = 1        # first lens dimension (-1: pinhole)
LY_TIME = 2        # time dimension (-1: no shutter)
LY_BLOCK = 3       # dimensions a bounce consumes without rr (rr, where played, is the slot after it)
LY_CHOICE = 4      # light choice within the block (-1: none)
LY_LIGHT = 5       # light u, v within the block (-1: none)
LY_COMP = 6        # component choice within the block (-1: none)
LY_BSDF = 7        # BSDF u, v within the block
LY_RR_START = 8    # first bounce that plays Russian roulette (0: off)
LY_SPAN = 9        # dimensions of a bounce's span without rr (even: LY_BLOCK and a pad when odd)
LY_SPAN_RR = 10    # dimensions of a bounce's span with rr (even: LY_BLOCK + 1 and a pad when odd)
LY_CAMERA = 11     # dimensions the camera consumes (pixel, lens, time; LY_BASE without its pad)
LY_SIZE = 12
# The pixel position is always the first two dimensions of a path.
DIM_PIXEL_X, DIM_PIXEL_Y = 0, 1
PAD = "pad"


def _even(n: int) -> int:
    return n + (n & 1)


@dataclass(frozen=True)
class DimensionLayout:
    lens: bool
    time: bool
    light_choice: bool
    light_uv: bool
    component: bool
    rr_start: int          # 0 = Russian roulette off

    @property
    def camera_names(self):
        """The camera's decisions: pixel position, lens position, time."""
        names = ["pixel.x", "pixel.y"]
        if self.lens:
            names += ["lens.u", "lens.v"]
        if self.time:
            names.append("time")
        return names

    @property
    def base_names(self):
        """The camera's span: its decisions, then ``camera.pad`` if they are odd in number."""
        names = self.camera_names
        return names + ["camera." + PAD] if len(names) % 2 else names

    @property
    def block_names(self):
        """Names of the decisions of a bounce, without the ``bounceK.`` prefix, without rr and pad."""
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

    def plays_roulette(self, k: int) -> bool:
        """Whether bounce k has the rr dimension."""
        return self.rr_start > 0 and k >= self.rr_start

    def span_names(self, k: int) -> list:
        """Names of bounce k's span without the prefix: its decisions, rr, and a pad when odd."""
        names = self.block_names + (["rr"] if self.plays_roulette(k) else [])
        return names + [PAD] if len(names) % 2 else names

    def bounce_base(self, k: int) -> int:
        """First dimension of bounce k (k >= 1); even."""
        base = len(self.base_names)
        for j in range(1, k):
            base += len(self.span_names(j))
        return base

    def names(self, bounces: int) -> list:
        """Names of every dimension up to and including bounce ``bounces`` (its pad included)."""
        out = list(self.base_names)
        for k in range(1, bounces + 1):
            out += [f"bounce{k}.{n}" for n in self.span_names(k)]
        return out

    def name(self, dim: int) -> str:
        """Name of dimension ``dim``."""
        k = 1
        while self.bounce_base(k + 1) <= dim:
            k += 1
        return self.names(k)[dim]

    def describe(self, dim: int) -> str:
        """Human label, e.g. "bounce 2 · BSDF u"."""
        n = self.name(dim)
        if not n.startswith("bounce"):
            return n.replace(".", " ")
        head, rest = n.split(".", 1)
        pretty = {"bsdf.u": "BSDF u", "bsdf.v": "BSDF v", "rr": "Russian roulette", "component": "component",
                  "light.choice": "light choice", "light.u": "light u", "light.v": "light v",
                  PAD: "pad (unused)"}[rest]
        return f"bounce {head[6:]} · {pretty}"

    def as_array(self) -> np.ndarray:
        a = np.full(LY_SIZE, -1, dtype=np.int64)
        camera = self.camera_names
        a[LY_BASE] = len(self.base_names)
        a[LY_CAMERA] = len(camera)
        a[LY_LENS] = camera.index("lens.u") if self.lens else -1
        a[LY_TIME] = camera.index("time") if self.time else -1
        block = self.block_names
        a[LY_BLOCK] = len(block)
        a[LY_SPAN] = _even(len(block))
        a[LY_SPAN_RR] = _even(len(block) + 1)
        a[LY_CHOICE] = block.index("light.choice") if self.light_choice else -1
        a[LY_LIGHT] = block.index("light.u") if self.light_uv else -1
        a[LY_COMP] = block.index("component") if self.component else -1
        a[LY_BSDF] = block.index("bsdf.u")
        a[LY_RR_START] = self.rr_start
        return a


def is_pad(name: str) -> bool:
    """Whether a dimension name (from :meth:`DimensionLayout.names`) is a pad, which no decision consumes."""
    return name.rsplit(".", 1)[-1] == PAD
