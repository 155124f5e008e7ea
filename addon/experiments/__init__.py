"""Experiments inside Blender: the projection viewer panel (Image Editor sidebar,
"Sampling Lab" tab), the "Compare samplers" modal operator and pixel forensics.

Drawing uses the tracer's numpy rasteriser (Blender has no matplotlib).
register()/unregister() are symmetric and can be repeated; nothing runs at
import time.
"""
from __future__ import annotations

from . import forensics, operators, panel, properties

_MODULES = (properties, operators, panel, forensics)


def register():
    for module in _MODULES:
        module.register()


def unregister():
    for module in reversed(_MODULES):
        module.unregister()
