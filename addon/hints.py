"""What the panels show besides the properties themselves: hints, warnings and row states.

The panels (``ui.py``, ``experiments/panel.py``, ``preferences.py``) only draw;
every decision about what to show is made here, in functions of plain
arguments (settings objects, objects, lists of lines) that tests call directly.
"""
from __future__ import annotations

from dataclasses import dataclass

SCENE_CHECK_LINES = 12        # warning lines shown in the Scene Check panel


@dataclass(frozen=True)
class Hint:
    """A line for a panel: ``layout.label(text=text, icon=icon)``, red when ``alert``."""

    text: str
    icon: str = "INFO"
    alert: bool = False


@dataclass(frozen=True)
class ChoiceRow:
    """How a choice property's row is drawn: greyed out when there is nothing to choose
    (``active`` False), red when the current value is not valid (``alert``)."""

    active: bool
    alert: bool


# -- Sampling panel --------------------------------------------------------------

def sampler_capabilities(settings):
    """(name, randomizations, mappings) of the settings' sampler -- a plug-in's from its
    file -- or None when the plug-in file cannot be read (see :func:`sampler_module_hints`)."""
    from .properties import capabilities
    try:
        name, rands, maps, _default = capabilities(settings)
    except (ValueError, KeyError):
        return None
    return name, rands, maps


def sampler_module_hints(settings) -> list:
    """Below the Sampler Module field (Plug-in File): why the file cannot be used."""
    from .properties import plugin_entry, plugin_path
    try:
        plugin_entry(plugin_path(settings))
    except ValueError as exc:
        return [Hint(str(exc), "ERROR", alert=True)]
    return []


def options_row(settings) -> ChoiceRow:
    """The Sampler Options row: greyed when the sampler takes no options, red when the text is refused."""
    from .properties import option_names, sampler_options
    try:
        names = option_names(settings)
        sampler_options(settings)
        bad = False
    except (ValueError, KeyError):
        names, bad = (), True
    return ChoiceRow(active=bool(names) or bool(settings.sampler_options), alert=bad and bool(settings.sampler_options))


def options_hints(settings) -> list:
    """Below the Sampler Options row: why the text is refused, or which options the sampler takes."""
    from .properties import option_names, sampler_options
    try:
        names = option_names(settings)
        sampler_options(settings)
    except ValueError as exc:
        return [Hint(str(exc), "ERROR", alert=True)]
    except KeyError:
        return []
    if names and not settings.sampler_options:
        return [Hint(f"options: {', '.join(names)} (key=value, comma separated)")]
    return []


def randomize_row(settings) -> ChoiceRow:
    caps = sampler_capabilities(settings)
    valid = caps[1] if caps else ()
    return ChoiceRow(active=len(valid) > 1, alert=settings.randomize not in valid)


def mapping_row(settings) -> ChoiceRow:
    caps = sampler_capabilities(settings)
    maps = caps[2] if caps else ()
    return ChoiceRow(active=len(maps) > 1, alert=settings.mapping not in maps)


def randomize_hints(settings) -> list:
    """Below the Randomization row: the valid randomizations when the current one is not valid,
    or that the sampler has none to choose."""
    caps = sampler_capabilities(settings)
    if caps is None:
        return []
    name, valid, _maps = caps
    if settings.randomize not in valid:
        return [Hint(f"{name} supports: {', '.join(valid)}", "ERROR", alert=True)]
    if len(valid) == 1:
        return [Hint(f"{name} is not randomized")]
    return []


def mapping_hints(settings) -> list:
    caps = sampler_capabilities(settings)
    if caps is None:
        return []
    name, _valid, maps = caps
    if settings.mapping not in maps:
        return [Hint(f"{name} supports the {', '.join(maps)} mapping", "ERROR", alert=True)]
    return []


# -- Light Paths panel ---------------------------------------------------------------

def unhittable_light(obj) -> bool:
    """A light the path integrator never hits: point or spot without a radius, or a
    sun of zero angle (the exporter makes the others disks, cones or light objects)."""
    if obj.type != "LIGHT":
        return False
    light = obj.data
    if light.type in {"POINT", "SPOT"}:
        return light.shadow_soft_size == 0.0
    return light.type == "SUN" and light.angle == 0.0


def light_path_hints(settings, objects) -> list:
    """The Light Paths panel's hints for ``settings`` and the scene's ``objects``."""
    hints = []
    if settings.rr_start_depth == 0 and settings.max_depth == 0:
        hints.append(Hint("Russian roulette off needs a bounce limit", "ERROR", alert=True))
    if settings.integrator == "path" and any(unhittable_light(o) for o in objects):
        hints.append(Hint("Path: lights without a radius or angle need Next-Event Estimation"))
    return hints


# -- Scene Check panel ---------------------------------------------------------------

def is_fatal(line: str) -> bool:
    """A Scene Check line that stops the render (the export raised)."""
    return line.startswith("error:")


def scene_check_hints(warnings, limit: int = SCENE_CHECK_LINES) -> list:
    """The Scene Check panel's lines for the scene's stored warnings (None: not checked yet)."""
    if warnings is None:
        return [Hint("Not checked yet", "NONE")]
    if not warnings:
        return [Hint("Everything in this scene is modelled", "CHECKMARK")]
    lines = [Hint(w, "CANCEL" if is_fatal(w) else "ERROR", alert=is_fatal(w)) for w in warnings[:limit]]
    if len(warnings) > limit:
        lines.append(Hint(f"... and {len(warnings) - limit} more (see the console after Check Scene)", "NONE"))
    return lines


# -- Image Editor tab (experiments) -------------------------------------------------

def viewer_hints(viewer_settings) -> list:
    """Below the viewer's sampler: why the chosen combination cannot be drawn."""
    from .properties import combination_problem
    problem = combination_problem(viewer_settings.sampler, viewer_settings.randomize)
    return [Hint(problem, "ERROR", alert=True)] if problem else []


def status_hints(status, width: int = 44) -> list:
    """A status text (the viewer's last message) wrapped into panel lines, red when it is an error."""
    if not status:
        return []
    error = status.startswith("error")
    return [Hint(line, "ERROR" if error else "NONE", alert=error) for line in wrap(status, width)]


def report_hints(lines) -> list:
    """Lines of a report (pixel forensics), an "error: ..." line in red."""
    return [Hint(line, "ERROR" if line.startswith("error") else "NONE", alert=line.startswith("error"))
            for line in lines or ()]


def compare_settings_hint(render_settings) -> Hint | None:
    """The render settings Compare Samplers takes from the scene (None without them)."""
    if render_settings is None:
        return None
    return Hint(f"Integrator: {render_settings.integrator}, mapping: {render_settings.mapping} "
                "(Render Properties)", "NONE")


def wrap(text: str, width: int) -> list:
    """Words of ``text`` in lines of at most ``width`` characters (longer words alone on a line)."""
    words, lines, cur = text.split(), [], ""
    for w in words:
        if len(cur) + len(w) + 1 > width and cur:
            lines.append(cur)
            cur = w
        else:
            cur = f"{cur} {w}".strip()
    if cur:
        lines.append(cur)
    return lines


# -- Preferences ----------------------------------------------------------------------

def threads_hint(default_threads: int, cores) -> Hint | None:
    """When Default Threads exceeds the cores: how many are used."""
    if cores and default_threads > cores:
        return Hint(f"This computer has {cores} cores: {cores} threads are used")
    return None
