"""Scenes built in code: the Cornell box (``sample_scenes/cornell_box.json`` is
written from here by ``sample_scenes/make_cornell_box.py``).
"""
from __future__ import annotations

import numpy as np

from .model import Camera, Component, Material, Mesh, Scene


def look_at(eye, target, up):
    """Camera-to-world matrix for a camera at ``eye`` looking at ``target``
    (the camera looks down its local -Z, +Y up)."""
    eye, target, up = (np.asarray(v, dtype=np.float64) for v in (eye, target, up))
    forward = target - eye
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, up)
    right /= np.linalg.norm(right)
    true_up = np.cross(right, forward)
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2], m[:3, 3] = right, true_up, -forward, eye
    return m


def quads_to_mesh(name, quads, material_id):
    """Triangulate planar quads given as (Q, 4, 3) corner arrays (corners in order)."""
    quads = np.asarray(quads, dtype=np.float64)
    verts = quads.reshape(-1, 3)
    base = 4 * np.arange(len(quads))[:, None]
    tris = np.concatenate([base + [0, 1, 2], base + [0, 2, 3]])
    return Mesh(name=name, vertices=verts, triangles=tris,
                material_ids=np.full(len(tris), material_id, dtype=np.int64))


# The measured Cornell box (Cornell University Program of Computer Graphics,
# "Cornell Box Data", y up, millimetres).  The light is lowered 0.1 mm below the
# ceiling so that the two do not coincide.
_FLOOR = [[552.8, 0, 0], [0, 0, 0], [0, 0, 559.2], [549.6, 0, 559.2]]
_LIGHT = [[343, 548.7, 227], [343, 548.7, 332], [213, 548.7, 332], [213, 548.7, 227]]
_CEILING = [[556, 548.8, 0], [556, 548.8, 559.2], [0, 548.8, 559.2], [0, 548.8, 0]]
_BACK = [[549.6, 0, 559.2], [0, 0, 559.2], [0, 548.8, 559.2], [556, 548.8, 559.2]]
_GREEN = [[0, 0, 559.2], [0, 0, 0], [0, 548.8, 0], [0, 548.8, 559.2]]
_RED = [[552.8, 0, 0], [549.6, 0, 559.2], [556, 548.8, 559.2], [556, 548.8, 0]]
_SHORT = [[[130, 165, 65], [82, 165, 225], [240, 165, 272], [290, 165, 114]],
          [[290, 0, 114], [290, 165, 114], [240, 165, 272], [240, 0, 272]],
          [[130, 0, 65], [130, 165, 65], [290, 165, 114], [290, 0, 114]],
          [[82, 0, 225], [82, 165, 225], [130, 165, 65], [130, 0, 65]],
          [[240, 0, 272], [240, 165, 272], [82, 165, 225], [82, 0, 225]]]
_TALL = [[[423, 330, 247], [265, 330, 296], [314, 330, 456], [472, 330, 406]],
         [[423, 0, 247], [423, 330, 247], [472, 330, 406], [472, 0, 406]],
         [[472, 0, 406], [472, 330, 406], [314, 330, 456], [314, 0, 456]],
         [[314, 0, 456], [314, 330, 456], [265, 330, 296], [265, 0, 296]],
         [[265, 0, 296], [265, 330, 296], [423, 330, 247], [423, 0, 247]]]


def cornell_box(width=256, height=256, scale=1.0) -> Scene:
    """The Cornell box in its original dimensions (millimetres × ``scale``) with
    its area light as an emissive mesh (radiance (17, 12, 4), emitting downwards).

    Camera: (278, 273, −800) looking along +z, 35 mm lens on a 25 mm film.
    Reflectances are the usual RGB fits of the measured spectra.
    """
    white, red, green, light = 0, 1, 2, 3
    materials = [
        Material("white", [Component("diffuse", (0.725, 0.71, 0.68))]),
        Material("red", [Component("diffuse", (0.63, 0.065, 0.05))]),
        Material("green", [Component("diffuse", (0.14, 0.45, 0.091))]),
        Material("light", [], emission=(17.0, 12.0, 4.0), emission_two_sided=False),
    ]
    meshes = [
        quads_to_mesh("floor", [_FLOOR], white), quads_to_mesh("ceiling", [_CEILING], white),
        quads_to_mesh("back", [_BACK], white), quads_to_mesh("green_wall", [_GREEN], green),
        quads_to_mesh("red_wall", [_RED], red), quads_to_mesh("short_block", _SHORT, white),
        quads_to_mesh("tall_block", _TALL, white), quads_to_mesh("light", [_LIGHT], light),
    ]
    for m in meshes:
        m.vertices = m.vertices * scale
    # Orient the light's triangles so that their normal (right-hand rule) points down.
    lt = meshes[-1]
    v = lt.vertices[lt.triangles]
    n = np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])
    flip = n[:, 1] > 0
    lt.triangles[flip] = lt.triangles[flip][:, ::-1]
    t = 12.5 / 35.0
    cam = Camera(to_world=look_at(np.array([278, 273, -800]) * scale, np.array([278, 273, 0]) * scale, [0, 1, 0]),
                 width=width, height=height, film_rect=(-t, t, -t, t))
    return Scene(camera=cam, materials=materials, meshes=meshes, background=(0.0, 0.0, 0.0),
                 render={"spp": 16, "integrator": "nee"}, meta={"name": "cornell_box"}, source="<cornell_box>")
