"""Render settings of the Sampling Lab engine: ``scene.sampling_lab``.

Every enum item has an explicit integer id (stored in .blend files) so items
can be reordered or renamed without breaking saved scenes.  Identifiers are the
tracer's own names, so ``scene.sampling_lab.sampler = "halton"`` and
``--sampler halton`` mean the same thing.
"""
from __future__ import annotations

import bpy
from bpy.props import EnumProperty, FloatProperty, IntProperty, PointerProperty, StringProperty

from ..tracer.sampling import catalogue as _catalogue   # Numba-free: parses the sampler modules

# Blender 5.0+ warns when a "//" path is stored in a path property not declared blend-relative;
# 4.2 does not know the option.
BLEND_RELATIVE_PATH = {"PATH_SUPPORTS_BLEND_RELATIVE"} if bpy.app.version >= (5, 0, 0) else set()

PLUGIN = "plugin"          # the sampler enum's item for a sampler module file (Sampler Module)
PLUGIN_ID = 999            # its stored id (built-ins: 0..998, from the catalogue, never renumbered)

# (identifier, label, description, integer id): the tracer's catalogue, read
# from the sampler modules' source (no Numba import), plus the plug-in item.
SAMPLERS = tuple((e.name, e.label or e.name, e.description or e.summary, e.sid)
                 for e in _catalogue.builtin_entries().values()) + (
    (PLUGIN, "Plug-in File", "A sampler module of your own (a Python file, see Sampler Module and "
     "docs/samplers-api.md)", PLUGIN_ID),)

RANDOMIZATIONS = tuple(_catalogue.RANDOMIZATIONS)

MAPPINGS = (
    ("per-pixel", "Per Pixel", "Each pixel takes its own sample sequence, decorrelated by a hash of the pixel", 0),
    ("global", "Global", "One sequence spans the whole image; pixel coordinates come from the first two dimensions", 1),
)

INTEGRATORS = (
    ("path", "Path (BSDF Sampling)", "BSDF sampling only: light is found when a path hits it; "
     "point and spot lights without a radius and suns of zero angle cannot be hit and stay black", 0),
    ("nee", "Next-Event Estimation", "Light sampling combined with BSDF sampling by multiple importance sampling", 1),
)

# The option names of each built-in sampler (its entry's ``options``), from the catalogue.
SAMPLER_OPTIONS = {e.name: tuple(e.options) for e in _catalogue.builtin_entries().values()}

# (randomizations, mappings, default randomization) of each built-in sampler, from the catalogue.
SAMPLER_CAPABILITIES = {e.name: (e.randomizations, e.mappings, e.default)
                        for e in _catalogue.builtin_entries().values()}
VALID_RANDOMIZATIONS = {name: cap[0] for name, cap in SAMPLER_CAPABILITIES.items()}
VALID_MAPPINGS = {name: cap[1] for name, cap in SAMPLER_CAPABILITIES.items()}


_entry_cache = {}


def plugin_entry(path: str):
    """The catalogue entry of the sampler module file ``path`` (read without
    importing it, cached by modification time); ValueError naming the file and
    the problem."""
    import os
    if not path:
        raise ValueError("choose the Python file of your sampler (the sampler is 'Plug-in File')")
    try:
        stamp = os.stat(path).st_mtime_ns
    except OSError:
        raise ValueError(f"{path}: no such file") from None
    hit = _entry_cache.get(path)
    if hit is None or hit[0] != stamp:
        hit = (stamp, _catalogue.read_entry(path, default_sid=_catalogue.PLUGIN_SID_BASE))
        _entry_cache[path] = hit
    return hit[1]


def capabilities(settings):
    """(sampler name, randomizations, mappings, default) of the settings' sampler
    (a plug-in's from its file); ValueError for an unreadable plug-in file."""
    if settings.sampler == PLUGIN:
        e = plugin_entry(_abspath(settings.sampler_module))
        return e.name, e.randomizations, e.mappings, e.default
    rands, maps, default = SAMPLER_CAPABILITIES[settings.sampler]
    return settings.sampler, rands, maps, default


def option_names(settings) -> tuple:
    """The names of the options the settings' sampler takes (a plug-in's from its file);
    ValueError for an unreadable plug-in file."""
    if settings.sampler == PLUGIN:
        return tuple(plugin_entry(_abspath(settings.sampler_module)).options)
    return SAMPLER_OPTIONS.get(settings.sampler, ())


def sampler_options(settings) -> dict:
    """The Sampler Options text (``strength=3``, ``base=7``) as ``tracer.render(sampler_options=)``;
    ValueError, one line, for a malformed text or an option the sampler does not take."""
    from ..tracer.base.labels import parse_options
    options = parse_options(settings.sampler_options)
    if options:
        name = capabilities(settings)[0]
        _catalogue.check_option_names(name, options, valid=option_names(settings))
    return dict(options)


def _abspath(path):
    return bpy.path.abspath(path) if path else path


def plugin_path(settings) -> str:
    """The absolute path of the settings' Sampler Module file."""
    return _abspath(settings.sampler_module)


def combination_problem(sampler: str, randomize: str, mapping: str = "per-pixel") -> str | None:
    """Why ``sampler`` + ``randomize`` + ``mapping`` cannot be rendered, or None when it can."""
    valid = VALID_RANDOMIZATIONS.get(sampler)
    if valid is None:
        return f"unknown sampler {sampler!r}"
    if randomize not in valid:
        return f"{sampler} does not support {randomize} randomization; choose one of: {', '.join(valid)}"
    if mapping not in VALID_MAPPINGS[sampler]:
        return f"{sampler} does not support the {mapping} mapping; choose one of: {', '.join(VALID_MAPPINGS[sampler])}"
    return None


def _sampler_changed(self, context):
    """Switching sampler keeps the randomization and the Sampler Options when they are valid, else
    takes the sampler's default randomization and no options."""
    try:
        _name, rands, maps, default = capabilities(self)
    except ValueError:
        return                      # a plug-in file not chosen yet / unreadable: reported at render time
    if self.randomize not in rands:
        self.randomize = default
    if self.mapping not in maps:
        self.mapping = maps[0]
    try:
        sampler_options(self)
    except ValueError:
        self.sampler_options = ""


class SamplingLabSettings(bpy.types.PropertyGroup):
    """Sampler and integrator of a Sampling Lab render (``scene.sampling_lab``)."""

    sampler: EnumProperty(name="Sampler", items=SAMPLERS, default="sobol", update=_sampler_changed,
                          description="Point set or sequence that drives every random number of a path")
    randomize: EnumProperty(name="Randomization", items=RANDOMIZATIONS, default="owen",
                            description="How the sampler's points are randomized between pixels and seeds")
    mapping: EnumProperty(name="Mapping", items=MAPPINGS, default="per-pixel",
                          description="How sample indices are assigned to pixels")
    spp: IntProperty(name="Samples", default=16, min=1, max=1 << 20, soft_max=4096,
                     description="Samples per pixel")
    seed: IntProperty(name="Seed", default=0, min=0, description="Seed of the randomization")
    integrator: EnumProperty(name="Integrator", items=INTEGRATORS, default="nee",
                             description="Light transport estimator")
    max_depth: IntProperty(name="Max Depth", default=0, min=0, max=1024, soft_max=64,
                           description="Most scattering events per path (Cycles' Max Bounces + 1); "
                                       "0 = no limit (Russian roulette ends paths)")
    rr_start_depth: IntProperty(name="Russian Roulette From", default=1, min=0, max=1024, soft_max=64,
                                description="First bounce at which Russian roulette may end paths "
                                            "(1 = from the first bounce); 0 = off, which needs a Max Depth")
    rr_threshold: FloatProperty(name="Roulette Below", default=0.5, min=0.001, max=1.0, precision=3,
                                description="A path plays Russian roulette once its throughput falls below "
                                            "this and survives with probability throughput / this; "
                                            "1 = the lecture's rule (survival = throughput)")
    outline_samples: IntProperty(name="Outline Samples", default=8, min=1, max=4096, soft_max=64,
                                 description="In pixels crossed by the outline of a light the camera sees, "
                                             "positions per sample over which the light found before the "
                                             "first bounce is averaged (a camera ray and a shadow ray each); "
                                             "1 = off")
    threads: IntProperty(name="Threads", default=0, min=0, max=1024,
                         description="Worker threads of the tracer; 0 = the add-on preference's "
                                     "Default Threads (all cores unless set)")
    sampler_options: StringProperty(name="Sampler Options", default="",
                                    description="The sampler's own options, key=value separated by commas "
                                                "(e.g. strength=3 for Orthogonal Array (Bush), base=7 for "
                                                "the Faure sequence); empty = the sampler's defaults.  "
                                                "Recorded in the EXR header and the stats line as "
                                                "name{key=value}:randomization")
    sampler_module: StringProperty(name="Sampler Module", subtype="FILE_PATH", default="",
                                   options=BLEND_RELATIVE_PATH, update=_sampler_changed,
                                   description="Python file of a plug-in sampler (INFO entry and @numba.njit "
                                               "value function, see docs/samplers-api.md); used when the "
                                               "sampler is Plug-in File")
    exr_path: StringProperty(name="EXR Output", subtype="FILE_PATH", default="", options=BLEND_RELATIVE_PATH,
                             description="Where the finished image is written as EXR with the render "
                                         "parameters in its header; empty = next to the .blend file "
                                         "(//sampling_lab_<scene>.exr) or the add-on's user folder")


CLASSES = (SamplingLabSettings,)


_register_classes, _unregister_classes = bpy.utils.register_classes_factory(CLASSES)


def register():
    _register_classes()
    bpy.types.Scene.sampling_lab = PointerProperty(type=SamplingLabSettings, name="Sampling Lab",
                                                   description="Sampling Lab render settings")


def unregister():
    del bpy.types.Scene.sampling_lab
    _unregister_classes()
