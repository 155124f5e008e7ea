"""The one preparation of every Sampling Lab render in Blender.

The render engine (F12, ``blender -b ... -f``, the Rendered viewport) and
every operator that renders or exports (Render with sampler, Export Scene,
Compare Samplers, Analyse Pixel, and ``addon/run.py`` before it starts a
render) call :func:`prepare_render`, which

1. checks that the tracer's packages can be imported (renders only),
2. resolves ``scene.sampling_lab`` into the keyword arguments of
   ``tracer.render`` (:func:`render_arguments`: sampler, its options, randomization,
   mapping, spp, seed, integrator, max depth, Russian roulette, threads with
   the add-on preference's default),
3. exports the evaluated scene (the settings are stored in the scene file's
   ``render`` block, so ``python -m tracer render`` renders it the same way)
   and files the exporter's warnings for the Scene Check panel.

Anything that stops the render raises :class:`PrepareError` whose text is one
line naming the property (by its label in the panel) or the scene element; the
callers show ``"Sampling Lab: " + str(error)`` through ``self.report`` /
``error_set``, the viewport's stats line or ``run.py``'s stderr.
"""
from __future__ import annotations

from dataclasses import dataclass

PREFIX = "Sampling Lab: "
WARNINGS_SHOWN = 5            # export warnings reported one by one; the rest are counted


class PrepareError(Exception):
    """A setting, the scene or a missing package stops the render (one line)."""


@dataclass
class PreparedRender:
    scene: object                # tracer.scene.model.Scene, ready for tracer.render
    kwargs: dict                 # tracer.render keyword arguments
    warnings: list               # the exporter's warnings (also in the Scene Check panel)
    export_seconds: float
    triangles: int


def property_name(settings, identifier: str) -> str:
    """The label a property has in the panel ("Max Depth" for ``max_depth``)."""
    rna = getattr(settings, "bl_rna", None)
    prop = rna.properties.get(identifier) if rna is not None else None
    return prop.name if prop is not None else identifier


def settings_problem(settings, *, sampler=True) -> str | None:
    """The first setting that cannot be rendered, as one line naming it, or None.

    ``sampler=False`` leaves out the sampler, randomization and mapping (Compare
    Samplers brings its own samplers and checks its list itself).
    """
    from .properties import capabilities
    if sampler:
        try:
            name, rands, maps, _default = capabilities(settings)
        except ValueError as exc:           # a plug-in file not chosen, missing or with a bad entry
            return f"{property_name(settings, 'sampler_module')}: {exc}"
        except KeyError:
            return f"{property_name(settings, 'sampler')}: unknown sampler {settings.sampler!r}"
        if settings.randomize not in rands:
            return (f"{property_name(settings, 'randomize')}: {name} does not support {settings.randomize} "
                    f"randomization; choose one of: {', '.join(rands)}")
        if settings.mapping not in maps:
            return (f"{property_name(settings, 'mapping')}: {name} does not support the {settings.mapping} "
                    f"mapping; choose one of: {', '.join(maps)}")
        from .properties import sampler_options
        try:
            sampler_options(settings)
        except ValueError as exc:
            return f"{property_name(settings, 'sampler_options')}: {exc}"
    if settings.rr_start_depth == 0 and settings.max_depth == 0:
        return (f"{property_name(settings, 'max_depth')}: Russian roulette is off "
                f"({property_name(settings, 'rr_start_depth')} = 0) and there is no bounce limit "
                f"({property_name(settings, 'max_depth')} = 0): paths would never end; "
                "set Max Depth or turn Russian roulette on")
    return None


def render_arguments(settings, *, sampler=True) -> dict:
    """``tracer.render`` keyword arguments of ``scene.sampling_lab`` (validated: PrepareError).

    0 in Max Depth means no limit (None); 0 Threads means the add-on
    preference's Default Threads (None: all cores).
    """
    problem = settings_problem(settings, sampler=sampler)
    if problem:
        raise PrepareError(problem)
    threads = int(settings.threads)
    if threads <= 0:
        from .runtime import default_threads
        threads = default_threads()
    kwargs = {
        "sampler": settings.sampler, "randomize": settings.randomize, "mapping": settings.mapping,
        "spp": int(settings.spp), "seed": int(settings.seed), "integrator": settings.integrator,
        "max_depth": int(settings.max_depth) if settings.max_depth > 0 else None,
        "rr_start_depth": int(settings.rr_start_depth), "rr_threshold": float(settings.rr_threshold),
        "outline_samples": int(settings.outline_samples), "threads": threads,
    }
    from .properties import PLUGIN, capabilities, plugin_path, sampler_options
    if sampler:
        options = sampler_options(settings)
        if options:
            kwargs["sampler_options"] = options
    if sampler and settings.sampler == PLUGIN:          # a sampler module file: its own name, registered by render()
        kwargs["sampler"] = capabilities(settings)[0]
        kwargs["sampler_module"] = plugin_path(settings)
    return kwargs


def _fit_threads(settings, kwargs) -> None:
    """Threads beyond what the tracer runs (Numba's thread count) cannot be rendered: the scene's
    own value is refused (PrepareError naming Threads), the preference's default is capped."""
    threads = kwargs["threads"]
    if threads is None:
        return
    import numba
    limit = int(numba.config.NUMBA_NUM_THREADS)
    if threads <= limit:
        return
    if settings.threads > 0:
        raise PrepareError(f"{property_name(settings, 'threads')}: {threads} is more than the {limit} threads "
                           "the tracer runs on this computer; set 0 for all of them")
    kwargs["threads"] = limit


def check(scene, *, render=True, sampler=True) -> dict:
    """Steps 1 and 2 of :func:`prepare_render` (no export): the tracer arguments, or PrepareError."""
    from . import runtime
    if render:
        problem = runtime.dependency_problem()
        if problem:
            raise PrepareError(problem)
    settings = scene.sampling_lab
    kwargs = render_arguments(settings, sampler=sampler)
    if render:
        _fit_threads(settings, kwargs)
    return kwargs


def prepare_render(depsgraph, scene=None, *, render=True, sampler=True, camera=None,
                   resolution=None, frame_set=None) -> PreparedRender:
    """Check, resolve the settings and export: everything a render needs (PrepareError otherwise).

    Parameters
    ----------
    depsgraph : bpy.types.Depsgraph
        The render depsgraph or ``context.evaluated_depsgraph_get()``.
    scene : bpy.types.Scene, optional
        Defaults to ``depsgraph.scene``.
    render : bool
        False for an export only (no kernels needed: the packages and the
        thread count are not checked).
    sampler : bool
        False: the scene's sampler settings are not used (Compare Samplers).
    camera : tracer Camera, optional
        Instead of the scene camera (the Rendered viewport's view).
    resolution : (width, height), optional
        The size Blender asks the engine for, when it differs from the camera's.
    frame_set : callable, optional
        How to evaluate the scene at the shutter's open and close (motion blur):
        the RenderEngine's ``frame_set``; default ``scene.frame_set``.
    """
    from .export import ExportError, export_depsgraph
    from .scene_check import store_warnings
    scene = scene or depsgraph.scene
    kwargs = check(scene, render=render, sampler=sampler)
    try:
        exported = export_depsgraph(depsgraph, scene=scene, settings=kwargs, camera=camera, frame_set=frame_set)
    except ExportError as exc:
        raise PrepareError(str(exc)) from None
    store_warnings(scene.name, exported.warnings, exported.report)
    cam = exported.scene.camera
    if resolution is not None and (cam.width, cam.height) != tuple(resolution):
        cam.width, cam.height = int(resolution[0]), int(resolution[1])
    return PreparedRender(scene=exported.scene, kwargs=kwargs, warnings=list(exported.warnings),
                          export_seconds=exported.seconds, triangles=exported.triangles)


def render_warnings(result, export_warnings) -> list:
    """The warnings of a finished render that the export did not already give (those are
    reported before the render starts)."""
    seen = set(export_warnings)
    return [w for w in getattr(result, "warnings", ()) if w not in seen]


def report_warnings(report, warnings, limit: int = WARNINGS_SHOWN) -> None:
    """``report({"WARNING"}, line)`` for the first ``limit`` export warnings, then one line counting the rest."""
    for w in warnings[:limit]:
        report({"WARNING"}, w)
    if len(warnings) > limit:
        report({"WARNING"}, f"... {len(warnings) - limit} more export warnings (Scene Check panel)")
