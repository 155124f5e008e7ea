"""Blender materials (Cycles node trees) -> tracer :class:`Material`.

Only the nodes a scene uses are modelled, each by the tracer components that
reproduce Cycles' closure (``intern/cycles/kernel/closure``):

================  ==========================================================
Node              Tracer material
================  ==========================================================
Diffuse BSDF      ``diffuse`` (Lambert; Oren-Nayar roughness is ignored)
Glossy BSDF       ``conductor`` GGX, ``fresnel="none"`` (colour constant)
Glass BSDF        ``dielectric`` with Roughness (0: smooth glass; above: GGX
                  microfacet glass, Cycles' ``microfacet_ggx_glass``)
Emission          emitted radiance = Color x Strength (two-sided, as Cycles)
Mix Shader        weights (1 - Fac) and Fac, recursively
Add Shader        both inputs, weight 1 each (renormalised if the sum > 1)
Principled BSDF   metallic: ``conductor`` with Schlick Fresnel, F0 = Base Color;
                  transmission: ``dielectric`` with IOR and Roughness, its
                  refraction tinted by sqrt(Base Color), its reflection untinted
                  (Cycles' Principled v2);
                  dielectric base: ``diffuse`` plus a GGX specular lobe with
                  F0 = ((IOR-1)/(IOR+1))^2 * 2 * Specular IOR Level, given a
                  constant weight equal to its hemispherical average
                  F0 + (1-F0)/21 (energy-matched to Fresnel layering);
                  emission = Emission Color x Emission Strength
================  ==========================================================

An Image Texture or Checker Texture node plugged (directly, or through reroutes)
into a colour or roughness input of these BSDFs becomes a tracer texture bound to
the lobe's colour or roughness (:class:`TextureTable`; the image's texels through
:func:`.images.linear_rgb`), looked up at the mesh's active UV map.  Other linked
inputs (and textures on inputs the tracer cannot texture: emission, a Principled
transmission's sqrt(Base Color), the specular tint) use the socket's own constant
value; unsupported nodes become a grey diffuse (albedo 0.8, Cycles' default
surface).  Each fallback is reported once per material.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Optional

import numpy as np

from .report import ExportReport

FALLBACK_ALBEDO = (0.8, 0.8, 0.8)


@dataclass
class _Lobe:
    type: str
    color: np.ndarray
    weight: float
    roughness: float = 0.5
    ior: float = 1.5
    fresnel: str = "none"
    reflection: Optional[np.ndarray] = None     # a dielectric's reflection tint; None: ``color``
    color_tex: Optional[int] = None             # index in the TextureTable driving ``color``
    rough_tex: Optional[int] = None             # ... driving ``roughness``


@dataclass
class _Closure:
    lobes: list = field(default_factory=list)
    emission: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def scaled(self, w: float) -> "_Closure":
        return _Closure([replace(lb, weight=lb.weight * w) for lb in self.lobes], self.emission * w)

    def add(self, other: "_Closure") -> "_Closure":
        return _Closure(self.lobes + other.lobes, self.emission + other.emission)


def _rgb(value) -> np.ndarray:
    v = np.array(tuple(value)[:3], dtype=np.float64)
    return np.where(np.isfinite(v), v, 0.0)


_INTERPOLATION = {"Closest": "closest", "Linear": "linear", "Cubic": "cubic", "Smart": "cubic"}
_EXTENSION = {"REPEAT": "repeat", "EXTEND": "extend", "CLIP": "clip", "MIRROR": "mirror"}


class TextureTable:
    """The scene's textures (tracer :class:`Texture`), each Blender node setting
    converted once: an image by (image, interpolation, extension), a checker by
    its colours and scale.  ``described[i]`` says what texture i is, for the report."""

    def __init__(self):
        self.textures = []
        self.described = []
        self._index = {}

    def _add(self, key, make, describe):
        if key not in self._index:
            self._index[key] = len(self.textures)
            self.textures.append(make())
            self.described.append(describe)
        return self._index[key]

    def image(self, node, rd) -> Optional[int]:
        """The texture of Image Texture ``node`` (None: not modelled, reported)."""
        from ...tracer.scene.model import Texture
        from .images import colour_space, linear_rgb, transparent
        image = node.image
        if image is None:
            rd.report.add(rd.owner, f"'{node.name}' has no image (Cycles renders it magenta): its input's "
                                    "constant value is used")
            return None
        if getattr(node, "projection", "FLAT") != "FLAT":
            rd.report.add(rd.owner, f"projection {node.projection} of '{node.name}' ignored: flat UV mapping")
        if image.source not in ("FILE", "GENERATED"):
            rd.report.add(rd.owner, f"image '{image.name}' ({image.source}) is not modelled: its input's "
                                    "constant value is used")
            return None
        interp = _INTERPOLATION.get(node.interpolation, "linear")
        ext = _EXTENSION.get(node.extension, "repeat")
        space = colour_space(image)
        key = ("image", image.name_full, interp, ext, space)
        if key in self._index:
            return self._index[key]
        try:
            texels = linear_rgb(image)
        except ValueError as exc:
            rd.report.add(rd.owner, f"{exc}: its input's constant value is used")
            return None
        if transparent(image):
            rd.report.add(rd.owner, f"alpha of image '{image.name}' ignored: colours as stored")
        packed = "packed" if image.packed_file is not None else "external"
        name = image.name
        return self._add(key, lambda: Texture("image", name=name, texels=texels, interpolation=interp,
                                              extension=ext),
                         f"image {name} ({node.interpolation}, {node.extension.capitalize()}, {space}, {packed})")

    def checker(self, node, rd) -> int:
        """The texture of Checker Texture ``node`` (its colours and scale as constants)."""
        from ...tracer.scene.model import Texture
        c1 = tuple(float(x) for x in np.clip(rd.color(node, "Color1"), 0.0, 1.0))
        c2 = tuple(float(x) for x in np.clip(rd.color(node, "Color2"), 0.0, 1.0))
        scale = rd.scalar(node, "Scale", 5.0)
        key = ("checker", c1, c2, scale)
        return self._add(key, lambda: Texture("checker", name=node.name, color1=c1, color2=c2, scale=scale),
                         f"checker {_fmt(c1)} / {_fmt(c2)} scale {scale:.3g}")


def _fmt(c):
    return "(" + ", ".join(f"{float(x):.3g}" for x in c) + ")"


def _texture_vector(node, rd):
    """Report a texture whose Vector input is not the active UV map (the tracer's
    coordinates): a checker left unlinked (Cycles: Generated coordinates), a Mapping
    node or another map."""
    sock = node.inputs.get("Vector")
    src = _follow(sock) if sock is not None else None
    if src is None:
        if node.type == "TEX_CHECKER":
            rd.report.add(rd.owner, f"'{node.name}' has no Vector input (Cycles: Generated coordinates): "
                                    "the active UV map is used")
        return
    out = _from_socket(sock)
    if src.type == "TEX_COORD" and out is not None and out.name == "UV":
        return
    if src.type == "UVMAP" and not src.uv_map:
        return
    what = f"UV map '{src.uv_map}'" if src.type == "UVMAP" else f"'{src.bl_label}'"
    rd.report.add(rd.owner, f"Vector of '{node.name}' is driven by {what}: the render-active UV map is used")


class _NodeReader:
    """Reads socket values of one material, reporting linked inputs once."""

    def __init__(self, owner: str, report: ExportReport, textures: Optional[TextureTable] = None):
        self.owner, self.report = owner, report
        self.textures = textures

    def texture(self, node, name, allowed=True) -> Optional[int]:
        """The texture (an index in the TextureTable) driving input ``name`` of ``node``:
        an Image or Checker Texture's Color output plugged into it; None otherwise (the
        input's constant is then used, and reported by :meth:`value`); -1 where such a
        texture is not modelled (``allowed`` False: the tracer cannot texture this
        input; an image without pixels), already reported."""
        sock = node.inputs.get(name)
        if sock is None or not sock.is_linked or self.textures is None:
            return None
        src = _follow(sock)
        if src is None or src.type not in ("TEX_IMAGE", "TEX_CHECKER"):
            return None
        out = _from_socket(sock)
        if out is not None and out.name != "Color":
            return None
        if not allowed:
            self.report.add(self.owner, f"'{src.name}' on input '{name}' of '{node.name}' is not modelled there: "
                                        "its constant value is used")
            return -1
        _texture_vector(src, self)
        k = self.textures.image(src, self) if src.type == "TEX_IMAGE" else self.textures.checker(src, self)
        return -1 if k is None else k

    def textured(self, node, name, allowed=True):
        """(constant value, texture index, -1 or None) of input ``name`` (see
        :meth:`texture`): an input driven by a texture is not reported as a linked one."""
        k = self.texture(node, name, allowed)
        if k is None:
            return None, None
        return node.inputs[name].default_value, k

    def value(self, node, name, default=None):
        sock = node.inputs.get(name)
        if sock is None:
            return default
        if sock.is_linked:
            src = _follow(sock)
            what = f"'{src.bl_label}'" if src is not None else "a link"
            self.report.add(self.owner, f"input '{name}' of '{node.name}' is driven by {what}: "
                                        "its constant value is used (of textures, only Image and Checker Texture are modelled)")
        return sock.default_value

    def color(self, node, name, default=(0.8, 0.8, 0.8)):
        return np.clip(_rgb(self.value(node, name, default)), 0.0, None)

    def color_tex(self, node, name, default=(0.8, 0.8, 0.8), allowed=True):
        """(colour, texture index or None) of a colour input."""
        value, k = self.textured(node, name, allowed)
        if k is None:
            return self.color(node, name, default), None
        return np.clip(_rgb(value), 0.0, None), (k if k >= 0 else None)

    def scalar_tex(self, node, name, default=0.0):
        """(value, texture index or None) of a scalar input (a texture's luminance)."""
        value, k = self.textured(node, name)
        if k is None:
            return self.scalar(node, name, default), None
        v = float(value)
        return (v if np.isfinite(v) else float(default)), (k if k >= 0 else None)

    def scalar(self, node, name, default=0.0):
        v = self.value(node, name, default)
        v = float(v)
        return v if np.isfinite(v) else float(default)


def _from_socket(socket):
    """The output socket feeding ``socket`` through reroutes (None when unlinked)."""
    seen = 0
    while socket is not None and socket.is_linked and seen < 64:
        link = socket.links[0]
        if link.from_node.type == "REROUTE":
            socket = link.from_node.inputs[0]
            seen += 1
            continue
        return link.from_socket
    return None


def _follow(socket):
    """The node feeding ``socket``, skipping reroutes and muted links; None when unlinked."""
    seen = 0
    while socket is not None and socket.is_linked and seen < 64:
        link = socket.links[0]
        if getattr(link, "is_muted", False) or not link.is_valid:
            return None
        node = link.from_node
        if node.type == "REROUTE":
            socket = node.inputs[0]
            seen += 1
            continue
        return node
    return None


def _single_scattering(node, rd: _NodeReader, what: str):
    """Report a rough glass lobe whose node asks for another distribution than GGX: the
    tracer's is single-scattering GGX (Multiscatter GGX adds the energy it loses)."""
    dist = getattr(node, "distribution", "GGX")
    if dist != "GGX":
        rd.report.add(rd.owner, f"{what} of '{node.name}' uses {dist}: rendered as single-scattering GGX")


def _principled(node, rd: _NodeReader) -> _Closure:
    base, base_tex = rd.color_tex(node, "Base Color")
    base = np.clip(base, 0.0, 1.0)
    metallic = float(np.clip(rd.scalar(node, "Metallic", 0.0), 0.0, 1.0))
    rough, rough_tex = rd.scalar_tex(node, "Roughness", 0.5)
    rough = float(np.clip(rough, 0.0, 1.0))
    ior = max(rd.scalar(node, "IOR", 1.5), 1.0 + 1e-4)
    trans = float(np.clip(rd.scalar(node, "Transmission Weight", 0.0), 0.0, 1.0))
    level = max(rd.scalar(node, "Specular IOR Level", 0.5), 0.0)
    tint = np.clip(rd.color(node, "Specular Tint", (1.0, 1.0, 1.0)), 0.0, 1.0)
    for name in ("Coat Weight", "Sheen Weight", "Subsurface Weight", "Thin Film Thickness"):
        if rd.scalar(node, name, 0.0) > 0.0:
            rd.report.add(rd.owner, f"'{name}' of '{node.name}' is not modelled and ignored")
    if rd.scalar(node, "Alpha", 1.0) < 1.0:
        rd.report.add(rd.owner, f"alpha of '{node.name}' ignored: the surface is opaque")
    if abs(rd.scalar(node, "Anisotropic", 0.0)) > 0.0:
        rd.report.add(rd.owner, f"anisotropy of '{node.name}' ignored: GGX is isotropic")
    if node.inputs.get("Normal") is not None and node.inputs["Normal"].is_linked:
        rd.report.add(rd.owner, f"normal map of '{node.name}' ignored")

    out = _Closure()
    if metallic > 0.0:
        out.lobes.append(_Lobe("conductor", base, metallic, rough, ior, "schlick", color_tex=base_tex,
                               rough_tex=rough_tex))
    dielectric = 1.0 - metallic
    if dielectric > 0.0 and trans > 0.0:
        if rough > 0.0:
            _single_scattering(node, rd, "rough transmission")
        # Cycles' Principled v2 (svm/closure.h): a GGX glass closure whose generalized-Schlick
        # Fresnel is the real dielectric one (Specular Tint white), reflection untinted and
        # refraction tinted by sqrt(Base Color) (so a ray through two interfaces gets Base Color).
        if np.any(tint < 1.0):
            rd.report.add(rd.owner, f"specular tint of the transmission of '{node.name}' ignored: "
                                    "its reflection is untinted")
        if base_tex is not None:
            rd.report.add(rd.owner, f"texture on 'Base Color' of '{node.name}' not modelled for its transmission "
                                    "(tinted by sqrt(Base Color)): the constant value is used there")
        out.lobes.append(_Lobe("dielectric", np.sqrt(base), dielectric * trans, rough, ior,
                               reflection=np.ones(3), rough_tex=rough_tex))
    opaque = dielectric * (1.0 - trans)
    if opaque > 0.0:
        f0 = ((ior - 1.0) / (ior + 1.0)) ** 2 * 2.0 * level * tint
        f0 = np.clip(f0, 0.0, 1.0)
        f_avg = float(np.clip(np.max(f0 + (1.0 - f0) / 21.0), 0.0, 1.0)) if np.any(f0 > 0) else 0.0
        if f_avg > 0.0:
            out.lobes.append(_Lobe("conductor", np.clip(f0 / f_avg, 0.0, 1.0), opaque * f_avg, rough, ior, "schlick",
                                   rough_tex=rough_tex))
        out.lobes.append(_Lobe("diffuse", base, opaque * (1.0 - f_avg), color_tex=base_tex))
    strength = rd.scalar(node, "Emission Strength", 0.0)
    if strength > 0.0:
        out.emission = rd.color_tex(node, "Emission Color", (1.0, 1.0, 1.0), allowed=False)[0] * strength
    return out


def _convert(node, rd: _NodeReader, depth: int = 0) -> _Closure:
    if node is None:
        return _Closure()
    if depth > 32:
        rd.report.add(rd.owner, "shader graph nested deeper than 32 nodes: the rest is ignored")
        return _Closure()
    t = node.type
    if getattr(node, "mute", False):
        rd.report.add(rd.owner, f"muted node '{node.name}' treated as no surface")
        return _Closure()
    if t == "BSDF_DIFFUSE":
        if rd.scalar(node, "Roughness", 0.0) > 0.0:
            rd.report.add(rd.owner, f"Oren-Nayar roughness of '{node.name}' ignored: Lambertian diffuse")
        color, tex = rd.color_tex(node, "Color")
        return _Closure([_Lobe("diffuse", np.clip(color, 0, 1), 1.0, color_tex=tex)])
    if t in ("BSDF_GLOSSY", "BSDF_ANISOTROPIC"):
        dist = getattr(node, "distribution", "GGX")
        if dist != "GGX":
            rd.report.add(rd.owner, f"'{node.name}' uses {dist}: rendered as single-scattering GGX")
        if abs(rd.scalar(node, "Anisotropy", 0.0)) > 0.0:
            rd.report.add(rd.owner, f"anisotropy of '{node.name}' ignored: GGX is isotropic")
        rough, rough_tex = rd.scalar_tex(node, "Roughness", 0.5)
        color, tex = rd.color_tex(node, "Color")
        return _Closure([_Lobe("conductor", np.clip(color, 0, 1), 1.0, float(np.clip(rough, 0.0, 1.0)), 1.5, "none",
                               color_tex=tex, rough_tex=rough_tex)])
    if t == "BSDF_GLASS":
        rough, rough_tex = rd.scalar_tex(node, "Roughness", 0.0)
        rough = float(np.clip(rough, 0.0, 1.0))
        if rough > 0.0 or rough_tex is not None:
            _single_scattering(node, rd, "rough glass")
        ior = max(rd.scalar(node, "IOR", 1.45), 1.0 + 1e-4)
        color, tex = rd.color_tex(node, "Color", (1, 1, 1))
        return _Closure([_Lobe("dielectric", np.clip(color, 0, 1), 1.0, rough, ior, color_tex=tex,
                               rough_tex=rough_tex)])
    if t == "EMISSION":
        color = rd.color_tex(node, "Color", (1, 1, 1), allowed=False)[0]
        return _Closure([], color * max(rd.scalar(node, "Strength", 1.0), 0.0))
    if t == "BSDF_PRINCIPLED":
        return _principled(node, rd)
    if t == "MIX_SHADER":
        fac = float(np.clip(rd.scalar(node, "Fac", 0.5), 0.0, 1.0))
        a = _convert(_follow(node.inputs[1]), rd, depth + 1).scaled(1.0 - fac)
        b = _convert(_follow(node.inputs[2]), rd, depth + 1).scaled(fac)
        return a.add(b)
    if t == "ADD_SHADER":
        return _convert(_follow(node.inputs[0]), rd, depth + 1).add(_convert(_follow(node.inputs[1]), rd, depth + 1))
    if t == "HOLDOUT":
        rd.report.add(rd.owner, f"holdout '{node.name}' rendered black")
        return _Closure()
    rd.report.add(rd.owner, f"node '{node.name}' ({node.bl_label}) is not supported: "
                            "replaced by a grey diffuse (albedo 0.8)")
    return _Closure([_Lobe("diffuse", np.array(FALLBACK_ALBEDO), 1.0)])


def _output_node(tree):
    for target in ("CYCLES", "ALL"):
        try:
            node = tree.get_output_node(target)
        except (TypeError, RuntimeError):
            node = None
        if node is not None:
            return node
    return None


def _to_material(name: str, closure: _Closure, report: ExportReport, owner: str):
    from ...tracer.scene.model import Component, Material

    # Merge identical lobes (e.g. a Mix of two diffuse BSDFs of one colour would
    # otherwise cost a component dimension for nothing).
    lobes = [lb for lb in closure.lobes if lb.weight > 0.0]
    total = sum(lb.weight for lb in lobes)
    if total > 1.0 + 1e-9:
        report.add(owner, f"shader weights sum to {total:.3g} > 1 (Add Shader): scaled down to 1 "
                          "to conserve energy")
        lobes = [replace(lb, weight=lb.weight / total) for lb in lobes]
    comps = []
    for lb in lobes:
        color = tuple(float(c) for c in np.clip(lb.color, 0.0, 1.0))
        refl = None if lb.reflection is None else tuple(float(c) for c in np.clip(lb.reflection, 0.0, 1.0))
        key = (lb.type, color, lb.roughness, lb.ior, lb.fresnel, refl, lb.color_tex, lb.rough_tex)
        for c in comps:
            if (c.type, c.color, c.roughness, c.ior, c.fresnel, c.reflection_color, c.color_texture,
                    c.roughness_texture) == key:
                c.weight = min(1.0, c.weight + lb.weight)
                break
        else:
            comps.append(Component(type=lb.type, color=color, weight=float(min(lb.weight, 1.0)),
                                   roughness=float(lb.roughness), ior=float(lb.ior), fresnel=lb.fresnel,
                                   reflection_color=refl, color_texture=lb.color_tex,
                                   roughness_texture=None if lb.type == "diffuse" else lb.rough_tex))
    emission = tuple(float(e) for e in np.clip(closure.emission, 0.0, None))
    return Material(name=name, components=comps, emission=emission, emission_two_sided=True)


def default_material():
    """Cycles' surface for objects without a material: grey diffuse."""
    from ...tracer.scene.model import Component, Material
    return Material(name="(default)", components=[Component(type="diffuse", color=FALLBACK_ALBEDO)])


def export_material(mat, report: ExportReport, textures: Optional[TextureTable] = None):
    """Convert one Blender material (None -> the default grey diffuse); its textures
    go into ``textures`` (None: textures are not modelled, their inputs' constants used)."""
    if mat is None:
        return default_material()
    owner = f"material '{mat.name}'"
    rd = _NodeReader(owner, report, textures)
    tree = mat.node_tree
    if tree is None:
        from ...tracer.scene.model import Component, Material
        color = tuple(float(c) for c in np.clip(_rgb(mat.diffuse_color), 0, 1))
        return Material(name=mat.name, components=[Component(type="diffuse", color=color)])
    out = _output_node(tree)
    if out is None:
        report.add(owner, "no active Material Output node: rendered black")
        return _to_material(mat.name, _Closure(), report, owner)
    surf = out.inputs.get("Surface")
    closure = _convert(_follow(surf) if surf is not None else None, rd)
    vol = out.inputs.get("Volume")
    if vol is not None and vol.is_linked:
        report.add(owner, "volume shader ignored: volumes are not modelled")
    disp = out.inputs.get("Displacement")
    if disp is not None and disp.is_linked:
        report.add(owner, "displacement ignored")
    return _to_material(mat.name, closure, report, owner)


def export_world(world, report: ExportReport) -> tuple:
    """Constant background radiance = Background Color x Strength (black without a world)."""
    if world is None:
        return (0.0, 0.0, 0.0)
    owner = f"world '{world.name}'"
    tree = world.node_tree
    if tree is None:
        return tuple(float(c) for c in np.clip(_rgb(world.color), 0, None))
    out = _output_node(tree)
    if out is None:
        report.add(owner, "no active World Output node: black background")
        return (0.0, 0.0, 0.0)
    node = _follow(out.inputs["Surface"])
    if node is None:
        return (0.0, 0.0, 0.0)
    rd = _NodeReader(owner, report)
    if node.type != "BACKGROUND":
        report.add(owner, f"node '{node.name}' ({node.bl_label}) is not supported: black background")
        return (0.0, 0.0, 0.0)
    rgb = rd.color(node, "Color", (0.05, 0.05, 0.05)) * max(rd.scalar(node, "Strength", 1.0), 0.0)
    if out.inputs.get("Volume") is not None and out.inputs["Volume"].is_linked:
        report.add(owner, "world volume ignored")
    return tuple(float(c) for c in rgb)
