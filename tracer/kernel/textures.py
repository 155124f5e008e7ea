"""Texture lookups at a surface hit: image textures (closest, linear and cubic
B-spline interpolation; repeat, extend, clip and mirror extension) and the
procedural checker, with Cycles' conventions (``src/kernel/device/cpu/image.h``,
``src/kernel/svm/checker.h``), and the per-hit lobe table of a textured material.

A texture is one row of the texture table ``tex`` (K, N_TEX_COLS); an image's
texels are rows of ``texels`` (N, 3) float32, linear RGB, row-major with row 0 the
bottom row of the image (Blender's order), starting at row ``T_OFFSET``.  A
texture coordinate (u, v) maps to the pixel-space point (u w, v h); pixel (i, j)
covers [i, i + 1) x [j, j + 1), so its centre is at (i + 1/2, j + 1/2).

Scenes without textures never reach this module: the integrator checks the
material's M_TEXTURED flag once per hit.
"""
import math

from numba import njit

from .bsdf import (C_ALPHA, C_B, C_G, C_IOR, C_KIND, C_R, C_RB, C_REFL_FOLLOWS, C_RG, C_RR, C_TEX_COLOR,
                   C_TEX_ROUGH, C_TYPE, DIELECTRIC, GGX, KIND_CONDUCTOR, KIND_DIELECTRIC, MIRROR, ROUGH_DIELECTRIC)
from ..scene.model import SMOOTH_ALPHA      # the rule of scene.model.renders_smooth, applied per hit here

# Columns of the texture table (K, N_TEX_COLS) float64.
T_TYPE, T_WIDTH, T_HEIGHT, T_OFFSET, T_INTERP, T_EXT, T_COLOR1, T_COLOR2, T_SCALE = 0, 1, 2, 3, 4, 5, 6, 9, 12
N_TEX_COLS = 13
TEX_IMAGE, TEX_CHECKER = 0, 1
INTERP_CLOSEST, INTERP_LINEAR, INTERP_CUBIC = 0, 1, 2
EXT_REPEAT, EXT_EXTEND, EXT_CLIP, EXT_MIRROR = 0, 1, 2, 3
INTERPOLATIONS = {"closest": INTERP_CLOSEST, "linear": INTERP_LINEAR, "cubic": INTERP_CUBIC}
EXTENSIONS = {"repeat": EXT_REPEAT, "extend": EXT_EXTEND, "clip": EXT_CLIP, "mirror": EXT_MIRROR}

# Rec. 709 luminance: a colour plugged into a roughness (a float) socket (Blender's
# implicit colour-to-float conversion, rgb_to_grayscale).
LUM_R, LUM_G, LUM_B = 0.2126, 0.7152, 0.0722

_JIT = dict(cache=True, nogil=True, inline="always")


@njit(**_JIT)
def _floor_frac(x):
    """(i, x - i) with i = floor(x) as Cycles' ``frac`` computes it: the truncation,
    less 1 for negative x (so a negative integer x gives i = x - 1, fraction 1)."""
    i = int(x) - (1 if x < 0.0 else 0)
    return i, x - i


@njit(**_JIT)
def _wrap(i, n, ext):
    """Texel index i wrapped into [0, n) for extension ``ext``; -1 outside the image
    for clip."""
    if ext == EXT_REPEAT:
        i = i % n
        return i + n if i < 0 else i
    if ext == EXT_EXTEND:
        return min(max(i, 0), n - 1)
    if ext == EXT_MIRROR:
        m = abs(i + (1 if i < 0 else 0)) % (2 * n)
        return 2 * n - m - 1 if m >= n else m
    return i if 0 <= i < n else -1


@njit(**_JIT)
def _texel(texels, off, w, ix, iy, c):
    """Channel c of texel (ix, iy) (wrapped; -1: outside, transparent black)."""
    if ix < 0 or iy < 0:
        return 0.0
    return float(texels[off + iy * w + ix, c])


@njit(**_JIT)
def bspline_weights(t):
    """The uniform cubic B-spline weights of the four texels around a point at
    fraction t in [0, 1) past the second one (Cycles' SET_CUBIC_SPLINE_WEIGHTS)."""
    t2 = t * t
    t3 = t2 * t
    return ((1.0 - t) ** 3 / 6.0, (3.0 * t3 - 6.0 * t2 + 4.0) / 6.0,
            (-3.0 * t3 + 3.0 * t2 + 3.0 * t + 1.0) / 6.0, t3 / 6.0)


@njit(**_JIT)
def _image(tex, texels, k, u, v):
    w = int(tex[k, T_WIDTH])
    h = int(tex[k, T_HEIGHT])
    off = int(tex[k, T_OFFSET])
    ext = int(tex[k, T_EXT])
    interp = int(tex[k, T_INTERP])
    x = u * w
    y = v * h
    if interp == INTERP_CLOSEST:
        ix, _fx = _floor_frac(x)
        iy, _fy = _floor_frac(y)
        ix = _wrap(ix, w, ext)
        iy = _wrap(iy, h, ext)
        return (_texel(texels, off, w, ix, iy, 0), _texel(texels, off, w, ix, iy, 1),
                _texel(texels, off, w, ix, iy, 2))
    # Linear and cubic sample around the point: texel centres are at half-integers.
    ix, tx = _floor_frac(x - 0.5)
    iy, ty = _floor_frac(y - 0.5)
    r = 0.0
    g = 0.0
    b = 0.0
    if interp == INTERP_LINEAR:
        for a in range(2):
            wy = ty if a else 1.0 - ty
            jy = _wrap(iy + a, h, ext)
            for e in range(2):
                wgt = wy * (tx if e else 1.0 - tx)
                jx = _wrap(ix + e, w, ext)
                r += wgt * _texel(texels, off, w, jx, jy, 0)
                g += wgt * _texel(texels, off, w, jx, jy, 1)
                b += wgt * _texel(texels, off, w, jx, jy, 2)
        return r, g, b
    ux = bspline_weights(tx)
    uy = bspline_weights(ty)
    for a in range(4):
        jy = _wrap(iy - 1 + a, h, ext)
        for e in range(4):
            wgt = uy[a] * ux[e]
            jx = _wrap(ix - 1 + e, w, ext)
            r += wgt * _texel(texels, off, w, jx, jy, 0)
            g += wgt * _texel(texels, off, w, jx, jy, 1)
            b += wgt * _texel(texels, off, w, jx, jy, 2)
    return r, g, b


@njit(**_JIT)
def checker_parity(x, y, z):
    """Cycles' svm_checker at the point (x, y, z) (already times the scale):
    ((|floor x'| mod 2 == |floor y'| mod 2) == |floor z'| mod 2) as 1.0 or 0.0, with
    the small offset x' = (x + 1e-6) * 0.999999 that keeps unit coordinates off the
    cell edges.  At z = 0 it is 1 where the parities of x' and y' differ."""
    xi = abs(int(math.floor((x + 0.000001) * 0.999999)))
    yi = abs(int(math.floor((y + 0.000001) * 0.999999)))
    zi = abs(int(math.floor((z + 0.000001) * 0.999999)))
    return 1.0 if (1 if xi % 2 == yi % 2 else 0) == zi % 2 else 0.0


@njit(**_JIT)
def texture_rgb(tex, texels, k, u, v):
    """Linear RGB of texture k at the texture coordinate (u, v); the checker is
    evaluated at (u, v, 0) times its scale (color1 where Cycles' svm_checker is 1)."""
    if tex[k, T_TYPE] == TEX_CHECKER:
        s = tex[k, T_SCALE]
        col = T_COLOR1 if checker_parity(u * s, v * s, 0.0) == 1.0 else T_COLOR2
        return tex[k, col], tex[k, col + 1], tex[k, col + 2]
    return _image(tex, texels, k, u, v)


@njit(**_JIT)
def _unit(x):
    return min(1.0, max(0.0, x))


@njit(**_JIT)
def textured_lobes(comp, first, n_comp, tex, texels, u, v, lobes):
    """Copy the material's lobes comp[first:first + n_comp] into ``lobes`` (a
    per-thread scratch table) with each textured colour and roughness looked up
    at (u, v), clamped to [0, 1] (the range of the constants); a textured
    roughness decides smooth against rough per hit, as scene_arrays does for a
    constant one."""
    for j in range(n_comp):
        c = first + j
        for col in range(comp.shape[1]):
            lobes[j, col] = comp[c, col]
        kc = int(comp[c, C_TEX_COLOR])
        if kc >= 0:
            r, g, b = texture_rgb(tex, texels, kc, u, v)
            r, g, b = _unit(r), _unit(g), _unit(b)
            lobes[j, C_R] = r
            lobes[j, C_G] = g
            lobes[j, C_B] = b
            if comp[c, C_REFL_FOLLOWS] != 0.0:
                lobes[j, C_RR] = r
                lobes[j, C_RG] = g
                lobes[j, C_RB] = b
        kr = int(comp[c, C_TEX_ROUGH])
        if kr >= 0:
            r, g, b = texture_rgb(tex, texels, kr, u, v)
            rough = _unit(LUM_R * r + LUM_G * g + LUM_B * b)
            alpha = rough * rough
            lobes[j, C_ALPHA] = alpha
            kind = comp[c, C_KIND]
            if kind == KIND_CONDUCTOR:
                lobes[j, C_TYPE] = MIRROR if alpha < SMOOTH_ALPHA else GGX
            elif kind == KIND_DIELECTRIC:
                lobes[j, C_TYPE] = ROUGH_DIELECTRIC if alpha >= SMOOTH_ALPHA and comp[c, C_IOR] != 1.0 else DIELECTRIC
    return lobes
