"""Add-on preferences (Edit > Preferences > Add-ons > Sampling Lab): kernel cache folder and its
size with a Clear Cache button, default thread count, background compilation after enabling.

Follows Blender's ``AddonPreferences`` conventions: ``bl_idname`` is the add-on's
package name (``bl_ext.<repository>.sampling_lab`` for the installed extension),
values are read with ``context.preferences.addons[<package>].preferences``
(:func:`runtime.preferences`).
"""
from __future__ import annotations

import os
import time

import bpy
from bpy.props import BoolProperty, IntProperty, StringProperty

from . import hints, runtime

_SIZE = {"at": -1e9, "bytes": 0, "folder": ""}
SIZE_REFRESH_SECONDS = 2.0


def _cache_size(folder: str) -> int:
    """Size of the cache folder, recomputed at most every two seconds (draw() runs on every redraw)."""
    now = time.monotonic()
    if folder != _SIZE["folder"] or now - _SIZE["at"] > SIZE_REFRESH_SECONDS:
        _SIZE.update(at=now, bytes=runtime.folder_size(folder), folder=folder)
    return _SIZE["bytes"]


def _forget_size():
    _SIZE["at"] = -1e9


class SamplingLabPreferences(bpy.types.AddonPreferences):
    bl_idname = runtime.ROOT_PACKAGE

    cache_dir: StringProperty(
        name="Kernel Cache Folder", subtype="DIR_PATH", default="",
        description="Where the compiled tracer kernels are kept (in a sampling_lab_numba folder inside it); "
                    "empty = the extension's user folder. Takes effect the next time Blender starts")
    default_threads: IntProperty(
        name="Default Threads", default=0, min=0, max=1024,
        description="Worker threads for scenes whose Threads setting is 0; 0 = all cores")
    background_compile: BoolProperty(
        name="Compile Kernels After Enabling", default=True,
        description="Compile (or load from the cache) the tracer's kernels in a background thread right after "
                    "the add-on is enabled, so that the first render does not wait for them")

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        col = layout.column(heading="Kernel Cache")
        col.prop(self, "cache_dir")
        folder = runtime.cache_folder()
        size = _cache_size(folder)
        box = col.box()
        box.label(text=f"In use: {folder}", icon="FILE_FOLDER")
        row = box.row()
        row.label(text=f"Size: {size / 1e6:.1f} MB")
        row.operator("sampling_lab.clear_cache", icon="TRASH")
        box.label(text=runtime.COMPILE.describe(), icon="INFO")
        layout.prop(self, "background_compile")
        layout.prop(self, "default_threads")
        hint = hints.threads_hint(self.default_threads, os.cpu_count())
        if hint is not None:
            layout.label(text=hint.text, icon=hint.icon)


class SAMPLING_LAB_OT_clear_cache(bpy.types.Operator):
    """Delete the compiled tracer kernels (the next Blender session compiles them again)"""

    bl_idname = "sampling_lab.clear_cache"
    bl_label = "Clear Cache"
    bl_options = {"REGISTER", "INTERNAL"}

    @classmethod
    def poll(cls, context):
        if runtime.COMPILE.running:
            cls.poll_message_set("The kernels are being compiled in the background")
            return False
        return True

    def execute(self, context):
        freed = runtime.clear_cache()
        _forget_size()
        self.report({"INFO"}, f"Sampling Lab: kernel cache cleared ({freed / 1e6:.1f} MB freed)")
        return {"FINISHED"}


CLASSES = (SamplingLabPreferences, SAMPLING_LAB_OT_clear_cache)

register, unregister = bpy.utils.register_classes_factory(CLASSES)
