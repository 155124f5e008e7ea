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

Linked inputs (textures) use the socket's own constant value; unsupported nodes
become a grey diffuse (albedo 0.8, Cycles' default surface).  Each fallback is
reported once per material.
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


class _NodeReader:
    """Reads socket values of one material, reporting linked inputs once."""

    def __init__(self, owner: str, report: ExportReport):
        self.owner, self.report = owner, report

    def value(self, node, name, default=None):
        sock = node.inputs.get(name)
        if sock is None:
            return default
        if sock.is_linked:
            src = _follow(sock)
            what = f"'{src.bl_label}'" if src is not None else "a link"
            self.report.add(self.owner, f"input '{name}' of '{node.name}' is driven by {what}: "
                                        "its constant value is used (textures are not modelled)")
        return sock.default_value

    def color(self, node, name, default=(0.8, 0.8, 0.8)):
        return np.clip(_rgb(self.value(node, name, default)), 0.0, None)

    def scalar(self, node, name, default=0.0):
        v = self.value(node, name, default)
        v = float(v)
        return v if np.isfinite(v) else float(default)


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
    base = np.clip(rd.color(node, "Base Color"), 0.0, 1.0)
    metallic = float(np.clip(rd.scalar(node, "Metallic", 0.0), 0.0, 1.0))
    rough = float(np.clip(rd.scalar(node, "Roughness", 0.5), 0.0, 1.0))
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
        out.lobes.append(_Lobe("conductor", base, metallic, rough, ior, "schlick"))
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
        out.lobes.append(_Lobe("dielectric", np.sqrt(base), dielectric * trans, rough, ior,
                               reflection=np.ones(3)))
    opaque = dielectric * (1.0 - trans)
    if opaque > 0.0:
        f0 = ((ior - 1.0) / (ior + 1.0)) ** 2 * 2.0 * level * tint
        f0 = np.clip(f0, 0.0, 1.0)
        f_avg = float(np.clip(np.max(f0 + (1.0 - f0) / 21.0), 0.0, 1.0)) if np.any(f0 > 0) else 0.0
        if f_avg > 0.0:
            out.lobes.append(_Lobe("conductor", np.clip(f0 / f_avg, 0.0, 1.0), opaque * f_avg, rough, ior, "schlick"))
        out.lobes.append(_Lobe("diffuse", base, opaque * (1.0 - f_avg)))
    strength = rd.scalar(node, "Emission Strength", 0.0)
    if strength > 0.0:
        out.emission = rd.color(node, "Emission Color", (1.0, 1.0, 1.0)) * strength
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
        return _Closure([_Lobe("diffuse", np.clip(rd.color(node, "Color"), 0, 1), 1.0)])
    if t in ("BSDF_GLOSSY", "BSDF_ANISOTROPIC"):
        dist = getattr(node, "distribution", "GGX")
        if dist != "GGX":
            rd.report.add(rd.owner, f"'{node.name}' uses {dist}: rendered as single-scattering GGX")
        if abs(rd.scalar(node, "Anisotropy", 0.0)) > 0.0:
            rd.report.add(rd.owner, f"anisotropy of '{node.name}' ignored: GGX is isotropic")
        rough = float(np.clip(rd.scalar(node, "Roughness", 0.5), 0.0, 1.0))
        return _Closure([_Lobe("conductor", np.clip(rd.color(node, "Color"), 0, 1), 1.0, rough, 1.5, "none")])
    if t == "BSDF_GLASS":
        rough = float(np.clip(rd.scalar(node, "Roughness", 0.0), 0.0, 1.0))
        if rough > 0.0:
            _single_scattering(node, rd, "rough glass")
        ior = max(rd.scalar(node, "IOR", 1.45), 1.0 + 1e-4)
        return _Closure([_Lobe("dielectric", np.clip(rd.color(node, "Color", (1, 1, 1)), 0, 1), 1.0, rough, ior)])
    if t == "EMISSION":
        return _Closure([], rd.color(node, "Color", (1, 1, 1)) * max(rd.scalar(node, "Strength", 1.0), 0.0))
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
        key = (lb.type, color, lb.roughness, lb.ior, lb.fresnel, refl)
        for c in comps:
            if (c.type, c.color, c.roughness, c.ior, c.fresnel, c.reflection_color) == key:
                c.weight = min(1.0, c.weight + lb.weight)
                break
        else:
            comps.append(Component(type=lb.type, color=color, weight=float(min(lb.weight, 1.0)),
                                   roughness=float(lb.roughness), ior=float(lb.ior), fresnel=lb.fresnel,
                                   reflection_color=refl))
    emission = tuple(float(e) for e in np.clip(closure.emission, 0.0, None))
    return Material(name=name, components=comps, emission=emission, emission_two_sided=True)


def default_material():
    """Cycles' surface for objects without a material: grey diffuse."""
    from ...tracer.scene.model import Component, Material
    return Material(name="(default)", components=[Component(type="diffuse", color=FALLBACK_ALBEDO)])


def export_material(mat, report: ExportReport):
    """Convert one Blender material (None -> the default grey diffuse)."""
    if mat is None:
        return default_material()
    owner = f"material '{mat.name}'"
    rd = _NodeReader(owner, report)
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
