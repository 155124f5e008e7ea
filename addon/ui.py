"""Render Properties panels of the Sampling Lab engine and the export warnings list.

Warnings are computed before rendering: a depsgraph update marks the scene
dirty and a debounced timer re-checks it (materials, lights, camera -- no mesh
arrays), so problems show in the panel before F12.
"""
from __future__ import annotations

import bpy
from bpy.app.handlers import persistent

from .properties import PLUGIN, VALID_MAPPINGS, VALID_RANDOMIZATIONS, capabilities

_WARNINGS: dict = {}          # scene name -> list of warning lines
_DIRTY = {"flag": True}
RECHECK_SECONDS = 0.5
MAX_LINES = 12


def store_warnings(scene_name: str, warnings: list) -> None:
    _WARNINGS[scene_name] = list(warnings)


def scene_warnings(scene_name: str):
    return _WARNINGS.get(scene_name)


def check_scene(context) -> list:
    """Export checks of the current scene without geometry; stores and returns the warnings."""
    from .export import scan_depsgraph
    warnings = scan_depsgraph(context.evaluated_depsgraph_get(), context.scene)
    store_warnings(context.scene.name, warnings)
    return warnings


def _recheck():
    _DIRTY["flag"] = False
    context = bpy.context
    scene = getattr(context, "scene", None)
    if scene is None or scene.render.engine != "SAMPLING_LAB":
        return None
    try:
        check_scene(context)
    except Exception as exc:          # a check must never break the UI
        store_warnings(scene.name, [f"error: scene check failed: {exc}"])
    for window in getattr(context.window_manager, "windows", ()):
        for area in window.screen.areas:
            if area.type == "PROPERTIES":
                area.tag_redraw()
    return None


@persistent
def _on_depsgraph_update(scene, depsgraph):
    if scene.render.engine != "SAMPLING_LAB" or bpy.app.background:
        return
    if not _DIRTY["flag"]:
        _DIRTY["flag"] = True
        bpy.app.timers.register(_recheck, first_interval=RECHECK_SECONDS)


class SamplingLabPanel:
    bl_space_type = "PROPERTIES"
    bl_region_type = "WINDOW"
    bl_context = "render"
    COMPAT_ENGINES = {"SAMPLING_LAB"}

    @classmethod
    def poll(cls, context):
        return context.engine in cls.COMPAT_ENGINES


class SAMPLING_LAB_PT_sampling(SamplingLabPanel, bpy.types.Panel):
    bl_label = "Sampling"

    def draw(self, context):
        s = context.scene.sampling_lab
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        layout.prop(s, "sampler")
        name, valid, maps = s.sampler, VALID_RANDOMIZATIONS.get(s.sampler, ()), VALID_MAPPINGS.get(s.sampler, ())
        if s.sampler == PLUGIN:
            layout.prop(s, "sampler_module")
            try:
                name, valid, maps, _default = capabilities(s)
            except ValueError as e:
                col = layout.column(align=True)
                col.alert = True
                col.label(text=str(e), icon="ERROR")
                return
        row = layout.row()
        row.active = len(valid) > 1
        row.alert = s.randomize not in valid
        row.prop(s, "randomize")
        if s.randomize not in valid:
            col = layout.column(align=True)
            col.alert = True
            col.label(text=f"{name} supports: {', '.join(valid)}", icon="ERROR")
        elif len(valid) == 1:
            layout.label(text=f"{name} is not randomized", icon="INFO")
        row = layout.row()
        row.active = len(maps) > 1
        row.alert = s.mapping not in maps
        row.prop(s, "mapping")
        if s.mapping not in maps:
            layout.label(text=f"{name} supports the {', '.join(maps)} mapping", icon="ERROR")
        layout.prop(s, "spp")
        layout.prop(s, "seed")


class SAMPLING_LAB_PT_light_paths(SamplingLabPanel, bpy.types.Panel):
    bl_label = "Light Paths"

    def draw(self, context):
        s = context.scene.sampling_lab
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        layout.prop(s, "integrator")
        layout.prop(s, "max_depth")
        layout.prop(s, "rr_start_depth")
        if s.rr_start_depth == 0 and s.max_depth == 0:
            box = layout.box()
            box.alert = True
            box.label(text="Russian roulette off needs a bounce limit", icon="ERROR")
        if s.integrator == "path" and any(_unhittable_light(o) for o in context.scene.objects):
            layout.label(text="Path: lights without a radius or angle need Next-Event Estimation", icon="INFO")


def _unhittable_light(obj):
    """A light the path integrator never hits: point or spot without a radius, or a
    sun of zero angle (the exporter makes the others disks, cones or light objects)."""
    if obj.type != "LIGHT":
        return False
    light = obj.data
    if light.type in {"POINT", "SPOT"}:
        return light.shadow_soft_size == 0.0
    return light.type == "SUN" and light.angle == 0.0


class SAMPLING_LAB_PT_performance(SamplingLabPanel, bpy.types.Panel):
    bl_label = "Performance"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        layout.prop(context.scene.sampling_lab, "threads")


class SAMPLING_LAB_PT_output(SamplingLabPanel, bpy.types.Panel):
    bl_label = "Sampling Lab Output"

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        layout.prop(context.scene.sampling_lab, "exr_path")
        col = layout.column(align=True)
        col.operator("sampling_lab.render_with_sampler", icon="RENDER_STILL")
        col.operator("sampling_lab.open_last_render", icon="IMAGE_DATA")
        col.operator("sampling_lab.export_scene", icon="EXPORT")


class SAMPLING_LAB_PT_warnings(SamplingLabPanel, bpy.types.Panel):
    bl_label = "Scene Check"

    def draw_header(self, context):
        warnings = scene_warnings(context.scene.name)
        if warnings:
            self.layout.label(text="", icon="ERROR")

    def draw(self, context):
        layout = self.layout
        warnings = scene_warnings(context.scene.name)
        row = layout.row()
        row.operator("sampling_lab.check_scene", icon="VIEWZOOM")
        if warnings is None:
            layout.label(text="Not checked yet")
            return
        if not warnings:
            layout.label(text="Everything in this scene is modelled", icon="CHECKMARK")
            return
        col = layout.column(align=True)
        for line in warnings[:MAX_LINES]:
            fatal = line.startswith("error:")
            sub = col.row()
            sub.alert = fatal
            sub.label(text=line, icon="CANCEL" if fatal else "ERROR")
        if len(warnings) > MAX_LINES:
            col.label(text=f"... and {len(warnings) - MAX_LINES} more (see the console after Check Scene)")


CLASSES = (SAMPLING_LAB_PT_sampling, SAMPLING_LAB_PT_light_paths, SAMPLING_LAB_PT_performance,
           SAMPLING_LAB_PT_output, SAMPLING_LAB_PT_warnings)


_register_classes, _unregister_classes = bpy.utils.register_classes_factory(CLASSES)


def register():
    _register_classes()
    if _on_depsgraph_update not in bpy.app.handlers.depsgraph_update_post:
        bpy.app.handlers.depsgraph_update_post.append(_on_depsgraph_update)


def unregister():
    if _on_depsgraph_update in bpy.app.handlers.depsgraph_update_post:
        bpy.app.handlers.depsgraph_update_post.remove(_on_depsgraph_update)
    if bpy.app.timers.is_registered(_recheck):
        bpy.app.timers.unregister(_recheck)
    _DIRTY["flag"] = True
    _unregister_classes()
