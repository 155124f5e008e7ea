"""Render Properties panels of the Sampling Lab engine.

The panels only draw: what to show besides the properties (hints, row states,
the Scene Check lines) comes from :mod:`.hints`, the stored warnings from
:mod:`.scene_check`.
"""
from __future__ import annotations

import bpy

from . import hints, scene_check
from .properties import PLUGIN


def draw_hints(layout, lines) -> None:
    """One label per :class:`.hints.Hint` (red rows for alerts)."""
    for hint in lines:
        row = layout.row()
        row.alert = hint.alert
        row.label(text=hint.text, icon=hint.icon)


def draw_choice(layout, settings, name, state) -> None:
    row = layout.row()
    row.active = state.active
    row.alert = state.alert
    row.prop(settings, name)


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
        if s.sampler == PLUGIN:
            layout.prop(s, "sampler_module")
            draw_hints(layout.column(align=True), hints.sampler_module_hints(s))
        draw_choice(layout, s, "sampler_options", hints.options_row(s))
        draw_hints(layout.column(align=True), hints.options_hints(s))
        draw_choice(layout, s, "randomize", hints.randomize_row(s))
        draw_hints(layout.column(align=True), hints.randomize_hints(s))
        draw_choice(layout, s, "mapping", hints.mapping_row(s))
        draw_hints(layout, hints.mapping_hints(s))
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
        layout.prop(s, "rr_threshold")
        layout.prop(s, "outline_samples")
        draw_hints(layout, hints.light_path_hints(s, context.scene.objects))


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


REPORT_LINES_SHOWN = 16        # lines of "Exported as" in the Scene Check panel


class SAMPLING_LAB_PT_warnings(SamplingLabPanel, bpy.types.Panel):
    bl_label = "Scene Check"

    def draw_header(self, context):
        if scene_check.scene_warnings(context.scene.name):
            self.layout.label(text="", icon="ERROR")

    def draw(self, context):
        layout = self.layout
        layout.row().operator("sampling_lab.check_scene", icon="VIEWZOOM")
        draw_hints(layout.column(align=True), hints.scene_check_hints(scene_check.scene_warnings(context.scene.name)))
        report = scene_check.scene_report(context.scene.name)
        if report:
            box = layout.box()
            box.label(text="Exported as", icon="EXPORT")
            col = box.column(align=True)
            for line in report[:REPORT_LINES_SHOWN]:
                col.label(text=line, icon="ERROR" if "-- approximated" in line else "CHECKMARK")
            if len(report) > REPORT_LINES_SHOWN:
                col.label(text=f"... {len(report) - REPORT_LINES_SHOWN} more (Export Scene writes all "
                               f"into the file's meta.export_report)")


CLASSES = (SAMPLING_LAB_PT_sampling, SAMPLING_LAB_PT_light_paths, SAMPLING_LAB_PT_performance,
           SAMPLING_LAB_PT_output, SAMPLING_LAB_PT_warnings)

register, unregister = bpy.utils.register_classes_factory(CLASSES)
