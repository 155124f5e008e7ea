"""Sampling Lab -- Blender extension entry point.

Blender imports this package as ``bl_ext.<repository>.sampling_lab`` and calls
:func:`register` / :func:`unregister`; everything Blender-specific lives in
``addon/``, the bpy-free path tracer in ``tracer/`` (imported lazily, relatively).
Importing this module does no work.
"""


def register():
    from .addon import register as _register
    _register()


def unregister():
    from .addon import unregister as _unregister
    _unregister()
