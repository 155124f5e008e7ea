"""The ``SAMPLING_LAB`` render engine (F12, ``blender -b -E SAMPLING_LAB -f 1``, Rendered viewport).

``render()`` exports the evaluated scene on the calling thread, starts the
tracer in a worker thread (nogil kernels) and polls it: progress bar, stats
line, Esc (``test_break``) cancels and keeps the samples done so far, the
Render Result refreshes after passes.  Errors go to ``report`` as one line (not also
``error_set``, which Blender repeats as a second report when the render ends).
No per-render state lives on the class (instances are not persistent).
``view_update``/``view_draw`` delegate to :mod:`.viewport`.
"""
from __future__ import annotations

import time
import traceback

import bpy

from .passes import rgba_rows

POLL_SECONDS = 0.05
REFRESH_SECONDS = 0.5


class SamplingLabRenderEngine(bpy.types.RenderEngine):
    bl_idname = "SAMPLING_LAB"
    bl_label = "Sampling Lab"
    bl_use_preview = False
    bl_use_eevee_viewport = True
    bl_use_postprocess = True

    def render(self, depsgraph):
        try:
            self._render(depsgraph)
        except Exception as exc:            # never let an exception escape into Blender
            traceback.print_exc()
            self._fail(f"Sampling Lab: internal error: {exc}")

    # Rendered viewport shading (addon/viewport.py)
    def view_update(self, context, depsgraph):
        from . import viewport
        try:
            viewport.view_update(self, context, depsgraph)
        except Exception as exc:
            traceback.print_exc()
            self.update_stats("", f"Sampling Lab: viewport error: {exc}")

    def view_draw(self, context, depsgraph):
        from . import viewport
        try:
            viewport.view_draw(self, context, depsgraph)
        except Exception as exc:
            traceback.print_exc()
            self.update_stats("", f"Sampling Lab: viewport error: {exc}")

    def __del__(self):
        # Blender frees the engine when Rendered shading ends (navigation keeps it): stop the worker.
        try:
            from . import viewport
            viewport.free(self)
        except Exception:
            pass

    def _stats(self, text: str):
        """Stats line in the render window; also printed in background runs (``-b``)."""
        self.update_stats("", text)
        if bpy.app.background:
            print(f"Sampling Lab | {text}", flush=True)

    def _fail(self, message: str):
        self.report({"ERROR"}, message)

    def _render(self, depsgraph):
        from . import output, runtime
        from .prepare import PREFIX, PrepareError, prepare_render, render_warnings, report_warnings
        from .render_job import RenderJob, done_line, stats_line

        t_start = time.perf_counter()
        scene = depsgraph.scene
        self._stats("exporting scene")
        try:
            prepared = prepare_render(depsgraph, scene, resolution=(self.resolution_x, self.resolution_y),
                                      frame_set=self.frame_set)
        except PrepareError as exc:
            return self._fail(f"{PREFIX}{exc}")
        report_warnings(self.report, prepared.warnings)
        cam = prepared.scene.camera
        width, height = cam.width, cam.height
        sampler, randomize = prepared.kwargs["sampler"], prepared.kwargs["randomize"]
        options = prepared.kwargs.get("sampler_options")
        warm = runtime.kernels_warm()
        self._stats("rendering" if warm else "compiling kernels (first run only)")
        t_handoff = time.perf_counter()
        job = RenderJob(prepared.scene, prepared.kwargs).start()
        result = self.begin_result(0, 0, width, height)
        combined = result.layers[0].passes["Combined"]
        shown_version, last_refresh = 0, 0.0
        cancelled = False
        note_shown = None
        while True:
            ended = job.wait(POLL_SECONDS)
            if job.note is not None and job.note != note_shown and not cancelled:
                note_shown = job.note
                self._stats(note_shown)
                self.report({"INFO"}, f"Sampling Lab: {note_shown}")
            if not ended and not cancelled and self.test_break():
                cancelled = True
                job.cancel()
                self._stats("cancelling (keeping the samples done so far)")
            version, done, total, image, sps = job.progress()
            if version != shown_version:
                self.update_progress(done / max(total, 1))
                if not cancelled:
                    self._stats(stats_line(done, total, sampler, randomize, sps, options))
                now = time.perf_counter()
                if not ended and image is not None and now - last_refresh >= REFRESH_SECONDS:
                    combined.rect.foreach_set(rgba_rows(image).ravel())
                    self.update_result(result)
                    last_refresh = now
                shown_version = version
            if ended:
                break
        if job.error is not None:
            self.end_result(result, cancel=True)
            err = job.error
            traceback.print_exception(type(err), err, err.__traceback__)
            return self._fail(f"{PREFIX}render failed: {job.error_text()}")
        res = job.result
        t_done = time.perf_counter()
        runtime.mark_kernels_warm()
        combined.rect.foreach_set(rgba_rows(res.image).ravel())
        self.end_result(result)
        self.update_progress(1.0)
        done = done_line(res)
        # What the render itself found (non-finite samples, paths past the sampler's dimensions, a light
        # only caustic paths reach, ...); the export's warnings were reported before the render.
        for line in render_warnings(res, prepared.warnings):
            self.report({"WARNING"}, f"{PREFIX}{line}")
        try:
            path = output.save_render(scene, res, prepared.export_seconds)
            self.report({"INFO"}, f"{PREFIX}{done}; EXR: {path}")
        except OSError as exc:
            self.report({"WARNING"}, f"{PREFIX}could not write the EXR: {exc}")
        output.LAST_TIMINGS[scene.name] = {
            "export": prepared.export_seconds, "before_handoff": t_handoff - t_start,
            "compile": res.compile_seconds, "prepare": res.prepare_seconds, "render": res.seconds,
            "job": t_done - t_handoff, "after_render": time.perf_counter() - t_done,
            "wall": time.perf_counter() - t_start, "triangles": prepared.triangles}
        self._stats(done)


def _panels_for_engine():
    """Built-in panels that make sense for this engine (Dimensions, Output, Camera, Light, ...)."""
    exclude = {
        "RENDER_PT_eevee_performance", "RENDER_PT_color_management", "RENDER_PT_color_management_curves",
        "RENDER_PT_color_management_display_settings", "RENDER_PT_color_management_white_balance",
        "RENDER_PT_simplify", "RENDER_PT_freestyle", "RENDER_PT_gpencil", "VIEWLAYER_PT_layer_passes",
        "VIEWLAYER_PT_filter", "RENDER_PT_hydra_debug",
    }
    include_extra = {"EEVEE_MATERIAL_PT_surface", "EEVEE_MATERIAL_PT_context_material", "EEVEE_WORLD_PT_surface",
                     "DATA_PT_EEVEE_light", "DATA_PT_light"}
    for panel in bpy.types.Panel.__subclasses__():
        engines = getattr(panel, "COMPAT_ENGINES", None)
        if not isinstance(engines, set) or panel.__name__ in exclude:
            continue
        if "BLENDER_RENDER" in engines or panel.__name__ in include_extra:
            yield panel


_ADDED_TO = []


def register():
    bpy.utils.register_class(SamplingLabRenderEngine)
    for panel in _panels_for_engine():
        if "SAMPLING_LAB" not in panel.COMPAT_ENGINES:
            panel.COMPAT_ENGINES.add("SAMPLING_LAB")
            _ADDED_TO.append(panel)


def unregister():
    from . import viewport
    viewport.stop_all()
    while _ADDED_TO:
        _ADDED_TO.pop().COMPAT_ENGINES.discard("SAMPLING_LAB")
    bpy.utils.unregister_class(SamplingLabRenderEngine)
