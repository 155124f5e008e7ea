"""Operators: export the scene file, render with a sampler and load the image, check the scene."""
from __future__ import annotations

import os
import time

import bpy
from bpy.props import StringProperty

from .modal_job import WorkerJobOperator
from .prepare import PREFIX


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
        from .prepare import PrepareError, prepare_render, report_warnings
        if not self.filepath:
            self.report({"ERROR"}, f"{PREFIX}no file path given")
            return {"CANCELLED"}
        path = bpy.path.ensure_ext(bpy.path.abspath(self.filepath), ".json")
        try:
            prepared = prepare_render(context.evaluated_depsgraph_get(), context.scene, render=False)
        except PrepareError as exc:
            self.report({"ERROR"}, f"{PREFIX}{exc}")
            return {"CANCELLED"}
        from ..tracer import SceneError, save_scene
        try:
            written = save_scene(prepared.scene, path)
        except (SceneError, OSError) as exc:
            self.report({"ERROR"}, f"{PREFIX}could not write {path}: {exc}")
            return {"CANCELLED"}
        report_warnings(self.report, prepared.warnings)
        self.report({"INFO"}, f"{PREFIX}exported {prepared.triangles} triangles to {written} "
                              f"({len(prepared.warnings)} warnings)")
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
        for name in ("sampler", "sampler_options", "randomize", "mapping", "spp", "seed", "integrator"):
            col.prop(s, name)

    def _start(self, context):
        from .prepare import PrepareError, prepare_render, report_warnings
        from .render_job import RenderJob
        try:
            prepared = prepare_render(context.evaluated_depsgraph_get(), context.scene)
        except PrepareError as exc:
            self.report({"ERROR"}, f"{PREFIX}{exc}")
            return None
        report_warnings(self.report, prepared.warnings)
        self._export_seconds = prepared.export_seconds
        self._names = (prepared.kwargs["sampler"], prepared.kwargs["randomize"])
        self._options = prepared.kwargs.get("sampler_options")
        return RenderJob(prepared.scene, prepared.kwargs).start()

    def _finish(self, context, job):
        from . import output, runtime
        from .render_job import done_line
        if job.error is not None:
            self.report({"ERROR"}, f"{PREFIX}render failed: {job.error_text()}")
            return {"CANCELLED"}
        runtime.mark_kernels_warm()
        scene = context.scene
        res = job.result
        try:
            path = output.save_render(scene, res, self._export_seconds)
        except OSError as exc:
            self.report({"ERROR"}, f"{PREFIX}could not write the EXR: {exc}")
            return {"CANCELLED"}
        image = output.load_image(path)
        output.show_image(context, image)
        self.report({"INFO"}, f"{PREFIX}{done_line(res)}; EXR: {path} (image '{image.name}')")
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
        context.workspace.status_text_set(stats_line(done, total, *self._names, sps, self._options)
                                          if done else f"{PREFIX}compiling kernels / first pass")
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
        self.report({"INFO"}, f"{PREFIX}opened {image.filepath}")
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
        from .hints import is_fatal
        from .scene_check import check_scene
        t0 = time.perf_counter()
        warnings = check_scene(context)
        for w in warnings:
            print(f"{PREFIX}{w}")
        fatal = [w for w in warnings if is_fatal(w)]
        what = f"{len(warnings)} problem(s), {len(fatal)} fatal" if warnings else "no problems"
        self.report({"WARNING"} if warnings else {"INFO"},
                    f"{PREFIX}{what} found in {time.perf_counter() - t0:.2f} s (Scene Check panel)")
        return {"FINISHED"}


CLASSES = (SAMPLING_LAB_OT_export_scene, SAMPLING_LAB_OT_render_with_sampler, SAMPLING_LAB_OT_open_last_render,
           SAMPLING_LAB_OT_check_scene)

register, unregister = bpy.utils.register_classes_factory(CLASSES)
