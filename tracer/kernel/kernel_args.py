"""The argument structs of the render kernel (:func:`tracer.kernel.integrator.render_rows`)
and the named slots of its integer arrays.

Four named tuples, built once per render in Python (:mod:`tracer.render`) and
passed to the Numba kernels as single arguments (Numba types a named tuple of
arrays and scalars by its fields, and caches kernels that take one):

``SceneArgs``    the flattened scene (:class:`tracer.kernel.scene_arrays.SceneArrays`);
                 for a scene with textures and / or motion, a struct with its fields
                 and ``TextureArgs``' and / or ``MotionArgs``' (``TexturedSceneArgs``,
                 ``MovingSceneArgs``, ``MovingTexturedSceneArgs``), which Numba
                 compiles a kernel of its own for
``FilmArgs``     image size, the accumulator, per-row statistics, the recorded pixel
``SamplerArgs``  the sampler context's tables (``ip``, ``tu``, ``tf``)
``Settings``     the dimension layout (``LY_*`` slots), the integer options
                 (``O_*`` slots), the float options (``F_*`` slots) and the
                 traversal stack size

This module does not import Numba.
"""
from __future__ import annotations

from collections import namedtuple
from typing import NamedTuple

import numpy as np

# Slots of the integer options array ``Settings.opts``.
O_NEE = 0              # 1: next-event estimation with MIS ("nee"), 0: BSDF sampling only ("path")
O_MAX_DEPTH = 1        # maximum number of scattering events; < 0: unlimited
O_POWER = 2            # 1: power heuristic, 0: balance heuristic
O_SAFETY_DEPTH = 3     # hard cut of a path (counted as truncated)
O_ROOT = 4             # root node of the solid geometry's BVH (-1: none)
O_LIGHT_ROOT = 5       # root node of the light objects' BVH (-1: none)
O_RR_CAP_DEPTH = 6     # bounce from which the Russian roulette survival is capped at 1 - 1 / it
O_OUTLINE_SAMPLES = 7  # positions per path sample at which an outline pixel evaluates the emission seen (1: off)
O_OUTLINE_LATTICE = 8  # generator of their rank-1 lattice of shifts (tracer.kernel.emitter_edges.lattice_generator)
N_OPTS = 9

# Slots of the float options array ``Settings.fopts``.
F_RR_THRESHOLD = 0     # Russian roulette survival min(1, max(beta) / it) (1: the lecture's rule)
N_FOPTS = 1

# Columns of the per-row statistics ``FilmArgs.stats`` (H, N_STATS).
S_OVERFLOW = 0         # paths that used more dimensions than the sampler has
S_DIMS = 1             # most dimensions a path of the row consumed
S_NONFINITE = 2        # samples dropped (non-finite or beyond the float32 range)
S_TRUNCATED = 3        # paths cut at the safety depth
S_RAYS = 4             # rays traced
N_STATS = 5

# Channels of the film accumulator ``FilmArgs.accum`` (H, W, channels).
A_SUM = 0              # 3 channels: the sums of the RGB sample values
A_SUM_SQ = 3           # 3 channels: the sums of their squares (render(moments=True) only)
N_ACCUM = 3            # channels without moments
N_ACCUM_MOMENTS = 6    # channels with moments


class SceneArgs(NamedTuple):
    """The scene arrays the kernels read (see :class:`tracer.kernel.scene_arrays.SceneArrays`)."""

    tri_v: np.ndarray        # (T, 9) vertices, BVH order
    tri_n: np.ndarray        # (T, 9) shading normals per corner
    tri_ng: np.ndarray       # (T, 3) unit geometric normals
    tri_i: np.ndarray        # (T, 3) int64: TI_MATERIAL, TI_SMOOTH, TI_LIGHT
    tri_eps: np.ndarray      # (T,) ray origin offset
    node_bounds: np.ndarray  # BVH nodes (both trees)
    node_info: np.ndarray
    mat: np.ndarray          # (M, N_MAT_COLS) M_* columns
    comp: np.ndarray         # (C, N_COMP_COLS) C_* columns
    lights: np.ndarray       # (L, N_LIGHT_COLS) L_* columns
    light_cdf: np.ndarray    # (L + 1,)
    hittable: np.ndarray     # (S,) int64: lights rays can hit
    background: np.ndarray   # (3,) RGB
    cam: np.ndarray          # (N_CAM,) CAM_* slots
    emitter_px: np.ndarray   # (H, W) uint8: pixels that may see an emitter's outline (tracer.kernel.emitter_edges)


class TextureArgs(NamedTuple):
    """What a scene with textured materials adds (:mod:`tracer.kernel.textures`,
    :func:`tracer.kernel.integrator.material_lobes`)."""

    tri_uv: np.ndarray       # (T, 6) texture coordinates per corner (read for textured materials only)
    tex: np.ndarray          # (K, N_TEX_COLS) T_* columns (tracer.kernel.textures)
    texels: np.ndarray       # (N, 3) float32 linear RGB texels


class MotionArgs(NamedTuple):
    """What moves in a scene with motion blur (:mod:`tracer.geometry.motion`,
    :mod:`tracer.kernel.camera_motion`); a path sample sees the scene at its time s."""

    tri_v1: np.ndarray       # (T, 9) corners at shutter close, BVH order; (0, 9): no mesh moves
    tri_n1: np.ndarray       # (T, 9) shading normals at shutter close; (0, 9) with tri_v1
    tri_moves: np.ndarray    # (T,) uint8: 1 where the triangle moves
    cam_motion: np.ndarray   # (N_CM,) CM_* slots of tracer.kernel.motion_arrays


# The kernel's scene struct of a scene with textures and / or motion: SceneArgs' fields, then
# TextureArgs' and / or MotionArgs'.  A struct type of its own per combination (not a field
# holding the feature's tuple: the parallel loop takes flat structs only), so that Numba compiles
# the kernel for it apart, and a scene without the feature runs the kernel it ran before the
# feature existed (the functions reading a feature's fields are chosen by the struct's type,
# tracer.geometry.motion, tracer.kernel.integrator.material_lobes).
TexturedSceneArgs = namedtuple("TexturedSceneArgs", SceneArgs._fields + TextureArgs._fields)
MovingSceneArgs = namedtuple("MovingSceneArgs", SceneArgs._fields + MotionArgs._fields)
MovingTexturedSceneArgs = namedtuple("MovingTexturedSceneArgs",
                                     SceneArgs._fields + TextureArgs._fields + MotionArgs._fields)
_SCENE_STRUCTS = {(False, False): SceneArgs, (True, False): TexturedSceneArgs,
                  (False, True): MovingSceneArgs, (True, True): MovingTexturedSceneArgs}


class FilmArgs(NamedTuple):
    """Where the samples go."""

    width: int
    height: int
    accum: np.ndarray        # (H, W, N_ACCUM or N_ACCUM_MOMENTS): A_SUM, A_SUM_SQ channels
    stats: np.ndarray        # (H, N_STATS) int64
    rec: np.ndarray          # (spp, D) values consumed by pixel (rec_x, rec_y); (0, 1) when not recording
    rec_x: int
    rec_y: int


class SamplerArgs(NamedTuple):
    """The sampler context's tables (:func:`tracer.sampling.make_context`)."""

    ip: np.ndarray           # int64 parameters (IP_* slots)
    tu: np.ndarray           # uint32 tables
    tf: np.ndarray           # float64 tables


class Settings(NamedTuple):
    """Integrator settings."""

    layout: np.ndarray       # int64 (LY_SIZE,): LY_* slots of the dimension layout
    opts: np.ndarray         # int64 (N_OPTS,): O_* slots
    fopts: np.ndarray        # float64 (N_FOPTS,): F_* slots
    stack_size: int          # BVH traversal stack entries


def scene_args(arrays):
    """The kernel view of a :class:`tracer.kernel.scene_arrays.SceneArrays`: a SceneArgs,
    with TextureArgs' fields where a material reads a texture (``arrays.max_lobes`` > 0)
    and MotionArgs' where something moves (``arrays.motion``)."""
    textured, moving = arrays.max_lobes > 0, arrays.motion is not None
    values = [getattr(arrays, name) for name in SceneArgs._fields]
    if textured:
        values += [getattr(arrays, name) for name in TextureArgs._fields]
    if moving:
        values += list(arrays.motion)
    return _SCENE_STRUCTS[textured, moving](*values)


def sampler_args(ctx) -> SamplerArgs:
    return SamplerArgs(ctx.ip, ctx.tu, ctx.tf)


def make_settings(layout_array, *, nee, max_depth, power, safety_depth, rr_cap_depth, root, light_root,
                  stack_size, rr_threshold, outline_samples=1, outline_lattice=1) -> Settings:
    """``max_depth`` None: unlimited; ``outline_samples`` 1: no supersampling of
    the emission seen directly in outline pixels."""
    opts = np.zeros(N_OPTS, dtype=np.int64)
    opts[O_NEE] = bool(nee)
    opts[O_MAX_DEPTH] = -1 if max_depth is None else max_depth
    opts[O_POWER] = bool(power)
    opts[O_SAFETY_DEPTH] = safety_depth
    opts[O_RR_CAP_DEPTH] = rr_cap_depth
    opts[O_ROOT] = root
    opts[O_LIGHT_ROOT] = light_root
    opts[O_OUTLINE_SAMPLES] = outline_samples
    opts[O_OUTLINE_LATTICE] = outline_lattice
    fopts = np.zeros(N_FOPTS, dtype=np.float64)
    fopts[F_RR_THRESHOLD] = rr_threshold
    return Settings(np.asarray(layout_array, dtype=np.int64), opts, fopts, int(stack_size))
