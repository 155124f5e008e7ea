"""The scene the tracer renders: plain data, no bpy, no Numba.

Everything is in world space, in scene units, linear Rec.709 RGB.  The same
objects are built by the JSON/NPZ loader (:mod:`tracer.scene.scene_io`), by the
Blender exporter and by hand from Python.  See ``docs/scene-format.md``.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional

import numpy as np

SCENE_FORMAT = "sampling-lab-scene"
SCENE_VERSION = 1

COMPONENT_TYPES = ("diffuse", "conductor", "dielectric")
TEXTURE_TYPES = ("image", "checker")
INTERPOLATIONS = ("closest", "linear", "cubic")
EXTENSIONS = ("repeat", "extend", "clip", "mirror")
LIGHT_TYPES = ("point", "spot", "directional")


@dataclass
class Camera:
    """Perspective camera (pinhole or thin lens).

    The camera looks down its local -Z axis with +Y up and +X right (Blender's
    convention).  ``film_rect`` = (x_min, x_max, y_min, y_max) is the image
    rectangle on the plane z = -1 in camera space, so lens, sensor fit and
    shift are already resolved.  Pixel (0, 0) is the top-left one.

    Motion blur: ``shutter`` (open, close) adds the ``time`` dimension; a path
    sample at the fraction s of it sees the camera at ``to_world`` blended
    towards ``to_world_close`` (decomposed: translation and scale linearly, the
    rotation by slerp, as Cycles) and every mesh with ``vertices_close`` at
    its vertices blended linearly.  Lights do not move.
    """

    to_world: np.ndarray                 # (4, 4) camera-to-world matrix
    width: int
    height: int
    film_rect: tuple                     # (x_min, x_max, y_min, y_max) at z = -1
    aperture_radius: float = 0.0         # thin-lens radius in scene units; 0 = pinhole
    focus_distance: float = 1.0          # distance of the plane in focus, along -Z
    shutter: Optional[tuple] = None      # (open, close) or None: no time dimension
    to_world_close: Optional[np.ndarray] = None   # (4, 4) at shutter close; None: the camera does not move


@dataclass
class Component:
    """One BSDF lobe of a material.

    type "diffuse":    Lambertian, ``color`` = albedo in [0, 1].
    type "conductor":  GGX microfacet reflection (visible-normal sampling),
                       ``roughness`` in [0, 1] (alpha = roughness**2, as Blender),
                       ``color`` = reflectance at normal incidence; with
                       ``fresnel`` "schlick" it tends to white at grazing angles,
                       with "none" it is constant (Blender's Glossy BSDF).
    type "dielectric": glass with index ``ior`` (Fresnel-weighted reflection /
                       refraction), ``color`` tints the refraction and, unless
                       ``reflection_color`` is given, the reflection too (Cycles'
                       Glass BSDF tints both, Principled transmission neither
                       reflection); ``roughness`` 0 (the
                       default) is ideal smooth glass, above it GGX microfacet
                       reflection and refraction (alpha = roughness**2, Cycles'
                       Glass BSDF; alpha < 1e-3 is smooth).
    ``weight`` is the lobe's mixing weight (weights of a material sum to <= 1).
    ``roughness`` left out (None) is the type's default, :func:`default_roughness`.
    ``color_texture`` / ``roughness_texture``: index of a scene texture that gives
    the colour (and a dielectric's reflection tint, unless ``reflection_color`` is
    given) or the roughness (the texture's Rec. 709 luminance) at each hit, looked
    up at the mesh's UVs and clamped to [0, 1]; None: the constant.
    """

    type: str
    color: tuple = (0.8, 0.8, 0.8)
    weight: float = 1.0
    roughness: Optional[float] = None
    ior: float = 1.5
    fresnel: str = "none"
    reflection_color: Optional[tuple] = None   # dielectric only; None: ``color``
    color_texture: Optional[int] = None        # index into Scene.textures
    roughness_texture: Optional[int] = None

    def __post_init__(self):
        if self.roughness is None:
            self.roughness = default_roughness(self.type)


# alpha = roughness**2 below which a microfacet lobe (conductor, dielectric) renders as
# its ideal smooth limit (mirror, smooth glass).
SMOOTH_ALPHA = 1e-3


def renders_smooth(c) -> bool:
    """Whether the tracer renders component ``c`` as an ideal smooth (delta) lobe: a
    conductor or dielectric with alpha = roughness**2 below :data:`SMOOTH_ALPHA`, or a
    dielectric of index 1, whose every microfacet refracts straight through (the smooth
    lobe's transmission, whose Fresnel there is 0 as well).  False for a diffuse lobe."""
    if c.type == "diffuse":
        return False
    return c.roughness ** 2 < SMOOTH_ALPHA or (c.type == "dielectric" and c.ior == 1.0)


def default_roughness(component_type) -> float:
    """Roughness of a component that does not give one: 0.5 for a conductor (Blender's
    Glossy BSDF), 0 (smooth) for a dielectric (and a diffuse lobe, which has none)."""
    return 0.5 if component_type == "conductor" else 0.0


@dataclass
class Texture:
    """A texture a component's colour or roughness can be bound to.

    type "image":   ``texels`` (H, W, 3) linear RGB (colour space already
                    applied), row 0 the bottom row (Blender's order); (u, v) maps
                    to the pixel-space point (u W, v H).  ``interpolation``
                    closest / linear / cubic (uniform cubic B-spline), ``extension``
                    repeat / extend / clip (transparent black outside) / mirror,
                    as Cycles' Image Texture node.
    type "checker": Cycles' Checker Texture at (u, v, 0) times ``scale``:
                    ``color1`` where the cells' parities of u and v differ.
    """

    type: str
    name: str = ""
    texels: Optional[np.ndarray] = None
    interpolation: str = "linear"
    extension: str = "repeat"
    color1: tuple = (0.8, 0.8, 0.8)
    color2: tuple = (0.2, 0.2, 0.2)
    scale: float = 5.0


@dataclass
class Material:
    name: str
    components: list = field(default_factory=list)   # list[Component]
    emission: tuple = (0.0, 0.0, 0.0)                 # emitted radiance (W / m^2 / sr)
    emission_two_sided: bool = True                   # Cycles mesh lights emit on both sides
    # A light object (Blender's area and sphere lights): its triangles emit but
    # neither scatter nor block any ray -- camera and bounce rays pass through,
    # collecting the emission; shadow rays ignore them (Cycles' lights).
    light_object: bool = False
    camera_visible: bool = True                       # light objects only: seen by camera rays


@dataclass
class Mesh:
    """Triangles in world space.  ``normals`` (V, 3) are per-vertex shading
    normals; ``smooth`` (T,) says which triangles use them (default all when
    normals are given).  ``material_ids`` (T,) index the scene's materials.
    ``vertices_close`` (V, 3): the positions at shutter close of a moving mesh
    (motion blur; those at open are ``vertices``), ``normals_close`` its normals
    then (default: ``normals``);
    ``uvs`` (T, 3, 2): the texture coordinates of each triangle's corners (a
    mesh whose materials use textures needs them)."""

    name: str
    vertices: np.ndarray                 # (V, 3) float
    triangles: np.ndarray                # (T, 3) int
    material_ids: np.ndarray             # (T,) int
    normals: Optional[np.ndarray] = None
    smooth: Optional[np.ndarray] = None
    vertices_close: Optional[np.ndarray] = None
    normals_close: Optional[np.ndarray] = None
    uvs: Optional[np.ndarray] = None     # (T, 3, 2) texture coordinates per triangle corner


@dataclass
class Light:
    """A light that is not geometry.

    point:       ``position``, ``intensity`` (W/sr, RGB); ``radius`` > 0 makes it
                 Cycles' point light with *Soft Falloff*: a disk of that radius,
                 centred at ``position`` and always facing the shaded point, of
                 radiance intensity / (pi radius^2) -- soft shadows, and the
                 irradiance I / (d^2 + r^2) of a facing disk instead of I / d^2.
                 Such a light is transparent (rays pass through it, collecting its
                 emission); camera rays see it only when ``camera_visible``.
    spot:        as point plus ``direction`` (where it shines), ``cone_angle``
                 (half angle, radians) and ``blend`` in [0, 1] (Cycles' smoothstep
                 falloff over the outer part of the cone).
    directional: ``direction`` (where the light travels), ``irradiance`` (W/m^2
                 on a surface facing it) and ``angle`` (angular diameter, radians;
                 0 = delta light).
    """

    type: str
    name: str = ""
    position: tuple = (0.0, 0.0, 0.0)
    direction: tuple = (0.0, 0.0, -1.0)
    intensity: tuple = (0.0, 0.0, 0.0)
    irradiance: tuple = (0.0, 0.0, 0.0)
    cone_angle: float = 0.5
    blend: float = 0.0
    angle: float = 0.0
    radius: float = 0.0                  # point and spot lights: the facing disk's radius
    camera_visible: bool = False         # a light with a radius: seen by camera rays


@dataclass
class Scene:
    camera: Camera
    materials: list = field(default_factory=list)    # list[Material]
    meshes: list = field(default_factory=list)       # list[Mesh]
    lights: list = field(default_factory=list)       # list[Light]
    textures: list = field(default_factory=list)     # list[Texture]
    background: tuple = (0.0, 0.0, 0.0)              # constant radiance of the environment
    render: dict = field(default_factory=dict)       # default render settings (spp, sampler, ...)
    meta: dict = field(default_factory=dict)         # free-form: source, exporter warnings, ...
    warnings: list = field(default_factory=list)     # filled by validation (dropped triangles, ...)
    source: str = "<memory>"                         # file it was loaded from, for messages
    arrays_source: str = ""                          # the .npz it was loaded from, for messages
