"""What the exporter made of a scene: its problems, and what each part became.

The exporter never aborts for something it can approximate: it substitutes a
documented fallback and records one warning line here (once per object or
material and problem).  Fatal problems (no camera, nothing to render, a
degenerate camera) raise :class:`ExportError`.

Beside the warnings, :meth:`ExportReport.became` records what each object,
material, light and the world were turned into (issue 29, item 6), so that a
user sees at once which parts are approximated: :meth:`ExportReport.lines`
gives one line per part, marked where the part has warnings.
"""
from __future__ import annotations


class ExportError(Exception):
    """A problem that makes the scene unrenderable (shown with ``report``/``error_set``)."""


class ExportReport:
    """Ordered, de-duplicated warnings: ``add("material 'Red'", "texture ignored")``,
    and what each part became: ``became("material 'Red'", "diffuse (0.8, 0.1, 0.1)")``."""

    def __init__(self):
        self._seen = set()
        self.warnings: list[str] = []
        self._became: dict[str, str] = {}
        self._warned: dict[str, int] = {}

    def add(self, owner: str, message: str) -> None:
        key = (owner, message)
        if key not in self._seen:
            self._seen.add(key)
            self.warnings.append(f"{owner}: {message}")
            self._warned[owner] = self._warned.get(owner, 0) + 1

    def became(self, owner: str, what: str) -> None:
        """Record what ``owner`` was exported as (the first record of an owner wins)."""
        self._became.setdefault(owner, what)

    def lines(self) -> list:
        """One line per exported part -- objects, lights, materials, the world, each in
        export order: ``owner: what it became``, with ``-- approximated (N warnings)``
        where the part has warnings."""
        out = []
        for owner, what in sorted(self._became.items(), key=lambda kv: _KIND_ORDER.get(kv[0].split(" ")[0], 9)):
            n = self._warned.get(owner, 0)
            mark = f" -- approximated ({n} warning{'s' if n != 1 else ''})" if n else ""
            out.append(f"{owner}: {what}{mark}")
        return out

    def __len__(self):
        return len(self.warnings)


_KIND_ORDER = {"camera": 0, "object": 1, "light": 2, "material": 3, "objects": 4, "world": 5}


def _rgb(c) -> str:
    return "(" + ", ".join(f"{float(x):.3g}" for x in c) + ")"


def describe_component(c, textures=()) -> str:
    """A tracer :class:`Component` in a few words; ``textures``: what each scene texture
    is (materials.TextureTable.described), named where the component uses one."""
    from ...tracer.scene.model import renders_smooth
    if c.type == "diffuse":
        what = f"diffuse {_rgb(c.color)}"
    elif c.type == "conductor":
        kind = "mirror" if renders_smooth(c) else f"GGX roughness {c.roughness:.3g}"
        fresnel = ", Schlick Fresnel" if c.fresnel == "schlick" else ""
        what = f"{kind} {_rgb(c.color)}{fresnel}"
    else:
        kind = "smooth glass" if renders_smooth(c) else f"GGX glass roughness {c.roughness:.3g}"
        what = f"{kind} IOR {c.ior:.4g}" + (f" tint {_rgb(c.color)}" if tuple(c.color) != (1.0, 1.0, 1.0) else "")
    for key, label in (("color_texture", "colour"), ("roughness_texture", "roughness")):
        k = getattr(c, key, None)
        if k is not None:
            what += f", {label}: {textures[k] if k < len(textures) else f'texture {k}'}"
    return what if c.weight >= 1.0 else f"{c.weight:.3g} x {what}"


def describe_material(m, textures=()) -> str:
    """A tracer :class:`Material` in a few words: its lobes (with their textures) and its emission."""
    parts = [describe_component(c, textures) for c in m.components]
    if any(e > 0.0 for e in m.emission):
        parts.append(f"emission {_rgb(m.emission)}" + (", two-sided" if m.emission_two_sided else ""))
    return " + ".join(parts) if parts else "black (no lobe, no emission)"


def describe_light(light) -> str:
    """A tracer :class:`Light` in a few words."""
    if light.type == "directional":
        size = f", angle {light.angle:.3g} rad" if light.angle > 0.0 else " (delta)"
        return f"sun, irradiance {_rgb(light.irradiance)}{size}"
    extent = f", disk of radius {light.radius:.3g} facing the shaded point" if light.radius > 0.0 else " (delta)"
    cone = f", cone half-angle {light.cone_angle:.3g} rad, blend {light.blend:.3g}" if light.type == "spot" else ""
    return f"{light.type} light, intensity {_rgb(light.intensity)} W/sr{extent}{cone}"
