"""Pixel forensics in the Image Editor's "Sampling Lab" tab: pick a pixel of the
Sampling Lab result (coordinates, or the Image Editor's 2-D cursor) and see the
values it consumed as a labelled projection, its estimated error by each
estimator, its sample indices and seed (:mod:`tracer.experiments.analysis.pixel_forensics`).

Settings: ``scene.sampling_lab_forensics``; operator
``sampling_lab.pixel_forensics``; image datablock "Sampling Lab Pixel".
Render settings come from the scene's Sampling Lab render properties.
"""
from __future__ import annotations

import bpy
from bpy.props import BoolProperty, IntProperty, PointerProperty, StringProperty

from .. import hints
from ..ui import draw_hints

IMAGE_NAME = "Sampling Lab Pixel"
FORENSICS_STATUS: dict = {}      # scene name -> list of text lines (or one "error: ..." line)


class SamplingLabForensicsSettings(bpy.types.PropertyGroup):
    """Controls of the pixel forensics panel."""

    pixel_x: IntProperty(name="Pixel X", default=0, min=0, description="Column of the pixel (0 = left)")
    pixel_y: IntProperty(name="Pixel Y", default=0, min=0, description="Row of the pixel (0 = top, as in the EXR)")
    use_cursor: BoolProperty(name="Use Image Cursor", default=False,
                             description="Take the pixel under the Image Editor's 2-D cursor")
    dims: StringProperty(name="Dimensions", default="pixel.x,pixel.y",
                         description="Pair of dimensions to project: indices or layout names, e.g. "
                                     "bounce1.bsdf.u,bounce1.bsdf.v")
    replicates: IntProperty(name="Replicates", default=3, min=0, max=64,
                            description="Whole renders (seeds seed..seed+R-1) for the replicate error estimate; "
                                        "0 or 1 = skip it")
    size: IntProperty(name="Image Size", default=384, min=128, max=2048,
                      description="Width and height of the projection image")


def cursor_pixel(space, width, height):
    """Pixel (x, y), row 0 at the top, under the Image Editor cursor (normalised image coordinates)."""
    u, v = float(space.cursor_location[0]), float(space.cursor_location[1])
    if u > 1.5 or v > 1.5:                # pixel coordinates (bottom-up)
        x, yb = int(u), int(v)
    else:
        x, yb = int(u * width), int(v * height)
    return min(max(x, 0), width - 1), min(max(height - 1 - yb, 0), height - 1)


def run_forensics(context, settings):
    """Export the scene, analyse the pixel, draw the projection; returns the report dict."""
    from ...tracer.experiments.viewer import projection
    from ...tracer.experiments.analysis.pixel_forensics import pixel_forensics, summary_lines
    from ...tracer.experiments.common.specs import parse_pair
    from ...tracer.experiments.viewer.view import pretty_dimension
    from ..prepare import prepare_render
    from .images import canvas_to_image, show
    scene = context.scene
    prepared = prepare_render(context.evaluated_depsgraph_get(), scene)
    tscene, kwargs = prepared.scene, prepared.kwargs
    w, h = tscene.camera.width, tscene.camera.height
    if settings.use_cursor and getattr(context, "space_data", None) is not None \
            and getattr(context.space_data, "type", "") == "IMAGE_EDITOR":
        x, y = cursor_pixel(context.space_data, w, h)
        settings.pixel_x, settings.pixel_y = x, y
    else:
        x, y = int(settings.pixel_x), int(settings.pixel_y)
    rep = pixel_forensics(tscene, (x, y), replicates=int(settings.replicates), **kwargs)
    names = rep["dimension_names"]
    i, j = parse_pair(settings.dims, flag="Dimensions", names=names)
    rec = rep["recorded"]
    if max(i, j) >= rec.shape[1]:
        raise ValueError(f"Dimensions: the render used {rec.shape[1]} dimensions; there is no dimension {max(i, j)}")
    import numpy as np
    pts = rec[:, [i, j]]
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    canvas, _ = projection.draw_projection(pts, size=int(settings.size))
    image = canvas_to_image(canvas, IMAGE_NAME)
    show(context, image)
    lines = summary_lines(rep)
    lines.append(f"projection: {pretty_dimension(names[i])} x {pretty_dimension(names[j])} "
                 f"({len(pts)}/{rep['spp']} samples reached both)")
    FORENSICS_STATUS[scene.name] = lines
    return rep


class SAMPLING_LAB_OT_pixel_forensics(bpy.types.Operator):
    """Analyse one pixel: consumed values, sample indices, seed and estimated error"""

    bl_idname = "sampling_lab.pixel_forensics"
    bl_label = "Analyse Pixel"
    bl_options = {"REGISTER"}

    @classmethod
    def poll(cls, context):
        scene = context.scene
        if scene is None or scene.camera is None:
            cls.poll_message_set("The scene needs an active camera")
            return False
        return hasattr(scene, "sampling_lab_forensics") and hasattr(scene, "sampling_lab")

    def execute(self, context):
        from ..prepare import PREFIX, PrepareError
        scene = context.scene
        try:
            rep = run_forensics(context, scene.sampling_lab_forensics)
        except (ValueError, PrepareError) as exc:
            FORENSICS_STATUS[scene.name] = [f"error: {exc}"]
            self.report({"ERROR"}, f"{PREFIX}{exc}")
            return {"CANCELLED"}
        x, y = rep["pixel"]
        self.report({"INFO"}, f"{PREFIX}pixel {x},{y} analysed ({rep['spp']} spp; Pixel Forensics panel)")
        return {"FINISHED"}


class SAMPLING_LAB_PT_forensics(bpy.types.Panel):
    bl_idname = "SAMPLING_LAB_PT_forensics"
    bl_label = "Pixel Forensics"
    bl_space_type = "IMAGE_EDITOR"
    bl_region_type = "UI"
    bl_category = "Sampling Lab"
    bl_options = {"DEFAULT_CLOSED"}

    @classmethod
    def poll(cls, context):
        return context.scene is not None and hasattr(context.scene, "sampling_lab_forensics")

    def draw(self, context):
        f = context.scene.sampling_lab_forensics
        layout = self.layout
        col = layout.column()
        col.use_property_split = True
        col.use_property_decorate = False
        col.prop(f, "use_cursor")
        row = col.row(align=True)
        row.active = not f.use_cursor
        row.prop(f, "pixel_x", text="Pixel")
        row.prop(f, "pixel_y", text="")
        col.prop(f, "dims")
        col.prop(f, "replicates")
        col.prop(f, "size")
        layout.operator("sampling_lab.pixel_forensics", icon="VIEWZOOM")
        lines = hints.report_hints(FORENSICS_STATUS.get(context.scene.name))
        if lines:
            draw_hints(layout.box(), lines)


CLASSES = (SamplingLabForensicsSettings, SAMPLING_LAB_OT_pixel_forensics, SAMPLING_LAB_PT_forensics)

_register_classes, _unregister_classes = bpy.utils.register_classes_factory(CLASSES)


def register():
    _register_classes()
    bpy.types.Scene.sampling_lab_forensics = PointerProperty(type=SamplingLabForensicsSettings,
                                                             name="Sampling Lab Pixel Forensics")


def unregister():
    del bpy.types.Scene.sampling_lab_forensics
    _unregister_classes()
