"""Operators: export the scene file, render with a sampler and load the image, check the scene."""
from __future__ import annotations

import os
import time

import bpy
from bpy.props import StringProperty

from .modal_job import WorkerJobOperator


def _report_warnings(op, warnings, limit=5):
    for w in warnings[:limit]:
        op.report({"WARNING"}, w)
    if len(warnings) > limit:
        op.report({"WARNING"}, f"... {len(warnings) - limit} more export warnings (Scene Check panel)")


class SAMPLING_LAB_OT_export_scene(bpy.types.Operator):
    """Export the evaluated scene as a Sampling Lab scene file (JSON + NPZ) for python -m tracer"""

    bl_idname = "sampling_lab.export_scene"
    bl_label = "Export Sampling Lab Scene"
    bl_options = {"REGISTER"}

    filepath: StringProperty(name="File Path", subtype="FILE_PATH", description="Scene file (.json) to write")
    filter_glob: StringProperty(default="*.json", options={"HIDDEN"})

    @classmethod
    def poll(cls, context):
        return context.scene is not None

    def invoke(self, context, event):
        if not self.filepath:
            stem = bpy.path.display_name_sans_ext(bpy.data.filepath) if bpy.data.filepath else context.scene.name
            self.filepath = bpy.path.ensure_ext(bpy.path.clean_name(stem), ".json")
        context.window_manager.fileselect_add(self)
        return {"RUNNING_MODAL"}

    def execute(self, context):
        from .export import ExportError, export_depsgraph
        from .ui import store_warnings
        if not self.filepath:
            self.report({"ERROR"}, "Sampling Lab: no file path given")
            return {"CANCELLED"}
        path = bpy.path.ensure_ext(bpy.path.abspath(self.filepath), ".json")
        settings = context.scene.sampling_lab
        try:
            kwargs = settings.render_kwargs()
        except ValueError as exc:
            self.report({"ERROR"}, f"Sampling Lab: {exc}")
            return {"CANCELLED"}
        try:
            exported = export_depsgraph(context.evaluated_depsgraph_get(), scene=context.scene, settings=kwargs)
        except ExportError as exc:
            self.report({"ERROR"}, f"Sampling Lab: {exc}")
            return {"CANCELLED"}
        store_warnings(context.scene.name, exported.warnings)
        from ..tracer import SceneError, save_scene
        try:
            written = save_scene(exported.scene, path)
        except (SceneError, OSError) as exc:
            self.report({"ERROR"}, f"Sampling Lab: could not write {path}: {exc}")
            return {"CANCELLED"}
        _report_warnings(self, exported.warnings)
        self.report({"INFO"}, f"Sampling Lab: exported {exported.triangles} triangles to {written} "
                              f"({len(exported.warnings)} warnings)")
        return {"FINISHED"}


class SAMPLING_LAB_OT_render_with_sampler(WorkerJobOperator, bpy.types.Operator):
    """Export the scene, render it with the chosen sampler, write the EXR and open it as an image"""

    bl_idname = "sampling_lab.render_with_sampler"
    bl_label = "Render with sampler…"
    bl_options = {"REGISTER"}

    _job = None
    _timer = None

    @classmethod
    def poll(cls, context):
        if context.scene is None or context.scene.camera is None:
            cls.poll_message_set("The scene needs an active camera")
            return False
        return True

    def invoke(self, context, event):
        return context.window_manager.invoke_props_dialog(self, width=360)

    def draw(self, context):
        s = context.scene.sampling_lab
        col = self.layout.column()
        col.use_property_split = True
        for name in ("sampler", "randomize", "mapping", "spp", "seed", "integrator"):
            col.prop(s, name)

    def _start(self, context):
        from .export import ExportError, export_depsgraph
        from .render_job import RenderJob
        from .ui import store_warnings
        settings = context.scene.sampling_lab
        try:
            kwargs = settings.render_kwargs()
            exported = export_depsgraph(context.evaluated_depsgraph_get(), scene=context.scene, settings=kwargs)
        except (ValueError, ExportError) as exc:
            self.report({"ERROR"}, f"Sampling Lab: {exc}")
            return None
        store_warnings(context.scene.name, exported.warnings)
        _report_warnings(self, exported.warnings)
        self._export_seconds = exported.seconds
        return RenderJob(exported.scene, kwargs).start()

    def _finish(self, context, job):
        from . import output
        if job.error is not None:
            self.report({"ERROR"}, f"Sampling Lab: render failed: {job.error}")
            return {"CANCELLED"}
        scene = context.scene
        res = job.result
        path = output.exr_path(scene, scene.sampling_lab)
        try:
            output.write_exr(path, res, {"blend_file": bpy.data.filepath, "scene": scene.name,
                                         "frame": scene.frame_current, "export_seconds": self._export_seconds})
        except OSError as exc:
            self.report({"ERROR"}, f"Sampling Lab: could not write {path}: {exc}")
            return {"CANCELLED"}
        output.LAST_RENDERS[scene.name] = path
        image = output.load_image(path)
        output.show_image(context, image)
        state = "cancelled, kept" if res.cancelled else "rendered"
        self.report({"INFO"}, f"Sampling Lab: {state} {res.spp} spp in {res.seconds:.2f} s -> {path} "
                              f"(image '{image.name}')")
        return {"FINISHED"}

    def execute(self, context):
        job = self._start(context)
        if job is None:
            return {"CANCELLED"}
        return self._launch(context, job, 0.1)

    def modal(self, context, event):
        from .render_job import stats_line
        job = self._job
        wm = context.window_manager
        if event.type == "ESC":
            job.cancel()
        if event.type != "TIMER" and job.running:
            return {"PASS_THROUGH"}
        _, done, total, _, sps = job.progress()
        wm.progress_update(done / max(total, 1))
        s = context.scene.sampling_lab
        context.workspace.status_text_set(stats_line(done, total, s.sampler, s.randomize, sps)
                                          if done else "Sampling Lab: compiling kernels / first pass")
        if job.running:
            return {"RUNNING_MODAL"}
        return self._end_modal(context)


class SAMPLING_LAB_OT_open_last_render(bpy.types.Operator):
    """Open the last Sampling Lab EXR of this scene as an image (Linear Rec.709)"""

    bl_idname = "sampling_lab.open_last_render"
    bl_label = "Open Last Render"
    bl_options = {"REGISTER"}

    @classmethod
    def poll(cls, context):
        from . import output
        path = output.LAST_RENDERS.get(context.scene.name) if context.scene else None
        if not path or not os.path.exists(path):
            cls.poll_message_set("No Sampling Lab render of this scene yet")
            return False
        return True

    def execute(self, context):
        from . import output
        image = output.load_image(output.LAST_RENDERS[context.scene.name])
        output.show_image(context, image)
        self.report({"INFO"}, f"Sampling Lab: opened {image.filepath}")
        return {"FINISHED"}


class SAMPLING_LAB_OT_check_scene(bpy.types.Operator):
    """List what the exporter cannot model in this scene (shown in the Scene Check panel)"""

    bl_idname = "sampling_lab.check_scene"
    bl_label = "Check Scene"
    bl_options = {"REGISTER"}

    @classmethod
    def poll(cls, context):
        return context.scene is not None

    def execute(self, context):
        from .ui import check_scene
        t0 = time.perf_counter()
        warnings = check_scene(context)
        for w in warnings:
            print(f"Sampling Lab: {w}")
        fatal = [w for w in warnings if w.startswith("error:")]
        what = f"{len(warnings)} problem(s), {len(fatal)} fatal" if warnings else "no problems"
        self.report({"WARNING"} if warnings else {"INFO"},
                    f"Sampling Lab: {what} found in {time.perf_counter() - t0:.2f} s (Scene Check panel)")
        return {"FINISHED"}


CLASSES = (SAMPLING_LAB_OT_export_scene, SAMPLING_LAB_OT_render_with_sampler, SAMPLING_LAB_OT_open_last_render,
           SAMPLING_LAB_OT_check_scene)

register, unregister = bpy.utils.register_classes_factory(CLASSES)
