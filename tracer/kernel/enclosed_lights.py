"""Delta lights wrapped in smooth glass or mirrors: light the integrators cannot carry.

A point or spot light without a radius cannot be hit by a ray, so its light
enters an estimate only through next-event estimation: a shadow ray from a
non-specular vertex straight to it.  When every ray leaving the light first
meets a smooth dielectric or a mirror (a lamp inside a glass bulb), no such
shadow ray exists: its light reaches the rest of the scene only along caustic
paths (light -> specular -> ... -> diffuse), which unidirectional path tracing
with or without NEE cannot sample (pbrt-v4, section 13.1; Veach 1997, section
8.3.2), and the image lacks it entirely.  :func:`enclosed_light_warnings` finds
such lights, so that the render says so instead of leaving them dark without a
word.  It probes the directions of a spherical Fibonacci lattice (Keinert et al.
2015) from each light; a light any probe of which escapes or meets a surface that
is not purely specular is not reported.  Only scenes with a delta light and a
purely specular material pay for the probes (the first call compiles ~1 s).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..geometry.bvh import intersect_bvh
from .bsdf import C_TYPE, DIELECTRIC, MIRROR
from .scene_arrays import M_COUNT, M_EMIT, M_FIRST, TI_MATERIAL

PROBES = 256        # directions per light: gaps of ~0.12 rad, finer than any opening a bulb's neck leaves


def fibonacci_directions(n: int) -> np.ndarray:
    """``n`` unit vectors, (n, 3), spread evenly over the sphere (spherical Fibonacci lattice)."""
    i = np.arange(n) + 0.5
    z = 1.0 - 2.0 * i / n
    phi = math.pi * (3.0 - math.sqrt(5.0)) * i
    s = np.sqrt(np.maximum(0.0, 1.0 - z * z))
    return np.stack([s * np.cos(phi), s * np.sin(phi), z], axis=1)


def specular_only_materials(arrays) -> np.ndarray:
    """(M,) bool: materials whose every lobe is a delta (smooth glass, mirror) and that do not emit."""
    out = np.zeros(len(arrays.mat), dtype=bool)
    for m, row in enumerate(arrays.mat):
        first, count = int(row[M_FIRST]), int(row[M_COUNT])
        lobes = arrays.comp[first:first + count, C_TYPE] if count else ()
        out[m] = (count > 0 and all(int(t) in (MIRROR, DIELECTRIC) for t in lobes)
                  and not np.any(row[M_EMIT:M_EMIT + 3] > 0.0))
    return out


@njit(cache=True, nogil=True)
def _first_hit_materials(origin, dirs, root, tri_v, tri_i, node_bounds, node_info, stack):
    out = np.full(len(dirs), -1, dtype=np.int64)
    o = (origin[0], origin[1], origin[2])
    for k in range(len(dirs)):
        d = (dirs[k, 0], dirs[k, 1], dirs[k, 2])
        tri, _t, _b0, _b1, _b2 = intersect_bvh(o, d, 0.0, math.inf, -1, False, root, tri_v, node_bounds,
                                               node_info, stack)
        if tri >= 0:
            out[k] = tri_i[tri, TI_MATERIAL]
    return out


def enclosed_light_warnings(scene, arrays, integrator: str) -> list:
    """One warning per point or spot light without a radius that every probe direction
    (within its cone, for a spot) shows enclosed by purely specular surfaces."""
    delta = [light for light in scene.lights if light.type in ("point", "spot") and light.radius <= 0.0]
    if not delta or arrays.root < 0:
        return []
    specular = specular_only_materials(arrays)
    if not specular.any():
        return []
    stack = np.empty(max(1, arrays.bvh_stack_size), dtype=np.int64)
    dirs_all = fibonacci_directions(PROBES)
    out = []
    for i, light in enumerate(delta):
        dirs = dirs_all
        if light.type == "spot":
            axis = np.asarray(light.direction, dtype=np.float64)
            axis = axis / np.linalg.norm(axis)
            dirs = dirs_all[dirs_all @ axis >= math.cos(light.cone_angle)]
            if not len(dirs):
                dirs = axis[None, :]
        hit = _first_hit_materials(np.asarray(light.position, dtype=np.float64), np.ascontiguousarray(dirs),
                                   arrays.root, arrays.tri_v, arrays.tri_i, arrays.node_bounds, arrays.node_info,
                                   stack)
        if np.all(hit >= 0) and np.all(specular[hit]):
            name = light.name or f"lights[{scene.lights.index(light)}]"
            out.append(f"light {name!r} is enclosed by smooth glass or mirrors: its light reaches other surfaces "
                       f"only along caustic paths (light -> specular -> diffuse), which the {integrator!r} "
                       f"integrator cannot sample, so it adds nothing to the image (give the light a radius, "
                       f"or the enclosure some roughness)")
    return out
