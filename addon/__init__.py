"""Blender side of Sampling Lab: render engine, settings, panels, operators, scene export.

Everything here imports bpy; the tracer is imported lazily and relatively
(``from ..tracer import ...`` inside functions) so that enabling the add-on
does no work and Numba's cache location is set before Numba is imported.
"""
from __future__ import annotations

from . import engine, experiments, operators, preferences, properties, runtime, scene_check, ui

_MODULES = (preferences, properties, scene_check, engine, operators, ui)


def register():
    runtime.configure_numba_cache()
    for module in _MODULES:
        module.register()
    experiments.register()
    runtime.schedule_background_compile()      # a timer: preferences exist once register() returned


def unregister():
    runtime.cancel_background_compile_timer()
    experiments.unregister()
    for module in reversed(_MODULES):
        module.unregister()
