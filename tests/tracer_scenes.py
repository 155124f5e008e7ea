"""Scenes with known answers for the tracer tests."""
import math
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from tracer.scene.model import Camera, Component, Material, Mesh, Scene  # noqa: E402
from tracer.scene.scenes import look_at, quads_to_mesh  # noqa: E402


def cube_quads(half=1.0, center=(0.0, 0.0, 0.0)):
    """The six faces of an axis-aligned cube as (6, 4, 3) quads, wound so that the
    right-hand-rule normals point outwards (the outside of a dielectric)."""
    c = np.asarray(center, dtype=float)
    h = half
    faces = []
    for axis in range(3):
        for sign in (-1.0, 1.0):
            u, v = [a for a in range(3) if a != axis]
            corners = []
            for du, dv in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
                p = np.zeros(3)
                p[axis] = sign * h
                p[u] = du * h
                p[v] = dv * h
                corners.append(c + p)
            n = np.cross(corners[1] - corners[0], corners[2] - corners[0])
            if n[axis] * sign < 0:          # wind every face so that its normal points outwards
                corners = corners[::-1]
            faces.append(corners)
    return np.array(faces)


def furnace_scene(albedo=0.5, emission=1.0, size=16, scale=1.0):
    """Camera at the centre of a closed cube whose walls all emit ``emission`` and
    reflect diffusely with ``albedo``: radiance is emission / (1 - albedo) everywhere."""
    mat = Material("wall", [Component("diffuse", (albedo,) * 3)], emission=(emission,) * 3)
    mesh = quads_to_mesh("cube", cube_quads(scale), 0)
    t = 1.5
    cam = Camera(to_world=look_at([0, 0, 0], [0.3, 0.2, 1.0], [0, 1, 0]), width=size, height=size,
                 film_rect=(-t, t, -t, t))
    return Scene(camera=cam, materials=[mat], meshes=[mesh], source="<furnace>")


def sky_scene(albedo=0.6, sky=2.0, size=16, kind="cube"):
    """A convex diffuse object (or a plane) under a uniform sky."""
    mat = Material("obj", [Component("diffuse", (albedo,) * 3)])
    if kind == "cube":
        mesh = quads_to_mesh("cube", cube_quads(1.0), 0)
        cam = Camera(to_world=look_at([3, 2.5, 4], [0, 0, 0], [0, 1, 0]), width=size, height=size,
                     film_rect=(-0.2, 0.2, -0.2, 0.2))
    else:
        mesh = quads_to_mesh("plane", [[[-10, 0, -10], [10, 0, -10], [10, 0, 10], [-10, 0, 10]]], 0)
        cam = Camera(to_world=look_at([0, 1, 0.5], [0, 0, 0], [0, 1, 0]), width=size, height=size,
                     film_rect=(-0.1, 0.1, -0.1, 0.1))
    return Scene(camera=cam, materials=[mat], meshes=[mesh], background=(sky,) * 3, source="<sky>")


def small_light_scene(half=0.05, height=1.0, radiance=100.0, albedo=0.5, two_sided=False, size=4):
    """A diffuse floor lit by a small square emitter facing down; the camera sees a
    tiny patch of floor straight below the light."""
    floor = quads_to_mesh("floor", [[[-50, -50, 0], [50, -50, 0], [50, 50, 0], [-50, 50, 0]]], 0)
    a, h = half, height
    light = quads_to_mesh("light", [[[-a, -a, h], [-a, a, h], [a, a, h], [a, -a, h]]], 1)
    mats = [Material("floor", [Component("diffuse", (albedo,) * 3)]),
            Material("light", [], emission=(radiance,) * 3, emission_two_sided=two_sided)]
    t = 0.001
    cam = Camera(to_world=look_at([0, 0, 0.5], [0, 0, 0], [0, 1, 0]), width=size, height=size,
                 film_rect=(-t, t, -t, t))
    return Scene(camera=cam, materials=mats, meshes=[floor, light], source="<small_light>")


def rectangle_irradiance(a, b, h):
    """Irradiance at the foot of the normal of a corner of an a x b rectangle at
    height h with unit radiance (the polygon form factor, times pi)."""
    A = math.hypot(a, h)
    B = math.hypot(b, h)
    return 0.5 * (a / A * math.atan(b / A) + b / B * math.atan(a / B))


def uv_sphere(radius, center, n_theta=12, n_phi=24, material=0, smooth=False, name="sphere"):
    """Triangulated sphere (outward winding) as a Mesh of ``material``; ``smooth``: with
    the exact sphere normals as shading normals (Blender's Shade Smooth)."""
    c = np.asarray(center, dtype=float)
    verts = [c + [0, 0, radius]]
    for i in range(1, n_theta):
        th = math.pi * i / n_theta
        for j in range(n_phi):
            ph = 2 * math.pi * j / n_phi
            verts.append(c + radius * np.array([math.sin(th) * math.cos(ph), math.sin(th) * math.sin(ph),
                                                math.cos(th)]))
    verts.append(c + [0, 0, -radius])
    tris = []
    ring = lambda i, j: 1 + (i - 1) * n_phi + (j % n_phi)   # noqa: E731
    last = len(verts) - 1
    for j in range(n_phi):
        tris.append([0, ring(1, j), ring(1, j + 1)])
        tris.append([last, ring(n_theta - 1, j + 1), ring(n_theta - 1, j)])
    for i in range(1, n_theta - 1):
        for j in range(n_phi):
            a, b, cc, d = ring(i, j), ring(i, j + 1), ring(i + 1, j), ring(i + 1, j + 1)
            tris += [[a, cc, d], [a, d, b]]
    verts = np.array(verts)
    normals = (verts - c) / radius if smooth else None
    return Mesh(name, verts, np.array(tris), np.full(len(tris), material, dtype=np.int64), normals=normals)


def textured_quad_scene(texture, sky=1.0, size=32, component="diffuse", uv_scale=1.0, roughness_texture=None):
    """The square [-1, 1]^2 of the plane z = 0, UVs (x + 1) / 2, (y + 1) / 2 times
    ``uv_scale``, facing a pinhole camera at (0, 0, 2) whose frame it fills exactly,
    under a uniform sky: the film is parallel to the quad, so a uniform point of
    the film is a uniform (u, v) in [0, uv_scale]^2, and a diffuse quad of albedo
    rho(u, v) shows rho(u, v) * sky there.  ``texture`` (a tracer Texture) gives the
    component's colour."""
    from tracer.scene.model import Texture  # noqa: F401  (the caller's type)
    quad = [[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]]
    mesh = quads_to_mesh("quad", [quad], 0)
    corners = (np.asarray(quad, dtype=float)[:, :2] + 1.0) / 2.0 * uv_scale
    mesh.uvs = corners[np.asarray(mesh.triangles)]
    comp = Component(component, (0.5, 0.5, 0.5), color_texture=0 if texture is not None else None,
                     roughness_texture=roughness_texture)
    cam = Camera(to_world=look_at([0, 0, 2], [0, 0, 0], [0, 1, 0]), width=size, height=size,
                 film_rect=(-0.5, 0.5, -0.5, 0.5))
    textures = [] if texture is None else [texture]
    if roughness_texture is not None and texture is None:
        textures = []
    return Scene(camera=cam, materials=[Material("quad", [comp])], meshes=[mesh], textures=textures,
                 background=(sky,) * 3, source="<textured_quad>")
