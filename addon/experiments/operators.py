"""Operators of the experiments: draw the projection, Compare samplers (modal)."""
from __future__ import annotations

import os

import bpy

from ..modal_job import WorkerJobOperator
from ..prepare import PREFIX, property_name
from .images import canvas_to_image, show

# Running comparisons by scene name (the worker jobs; not stored in the .blend).
ACTIVE_JOBS: dict = {}

CHART_IMAGES = {"spp": "Sampling Lab Error vs spp", "seconds": "Sampling Lab Error vs seconds",
                "crops": "Sampling Lab Crops"}


class SAMPLING_LAB_OT_draw_projection(bpy.types.Operator):
    """Draw the projection of the chosen sampler dimensions into an image (and the PNG if set)"""

    bl_idname = "sampling_lab.draw_projection"
    bl_label = "Draw Projection"
    bl_options = {"REGISTER"}

    @classmethod
    def poll(cls, context):
        return context.scene is not None

    def execute(self, context):
        from .status import VIEWER_STATUS
        from .viewer import update_viewer
        image = update_viewer(context.scene, context)
        status = VIEWER_STATUS.get(context.scene.name, "")
        if image is None:
            self.report({"ERROR"}, f"{PREFIX}{status}")
            return {"CANCELLED"}
        self.report({"INFO"}, f"{PREFIX}{status} (image '{image.name}')")
        return {"FINISHED"}


# What Compare Samplers takes from the scene's render settings (prepare_render resolves them); the
# outline lattice is the panel's own setting (default 1: off), not the render panel's.
STUDY_RENDER_ARGUMENTS = ("integrator", "max_depth", "rr_start_depth", "rr_threshold", "mapping", "threads")


def _check_mapping(specs, render_settings):
    """Every listed sampler must support the scene's mapping (ValueError naming the first that does not)."""
    from ..properties import combination_problem
    for spec in specs:
        problem = combination_problem(spec.sampler, spec.randomize, render_settings.mapping)
        if problem:
            raise ValueError(f"{property_name(render_settings, 'mapping')}: {problem}")


def _output_dir(scene, settings):
    if settings.output_dir:
        return bpy.path.abspath(settings.output_dir)
    from ..runtime import user_dir
    safe = "".join(c if c.isalnum() or c in "-_" else "_" for c in scene.name)
    return os.path.join(user_dir("compare"), safe)


def publish_results(context, scene, summary, outdir):
    """Charts and crop montage as images (and PNGs in ``outdir``); summary rows into the settings."""
    from ...tracer.experiments.viewer import charts
    from ...tracer.experiments.viewer.raster import write_png
    from ...tracer.experiments.studies.study import _load_crops, series_of_summary
    from ...tracer.base.labels import is_sampler_label
    settings = scene.sampling_lab_compare
    settings.rows.clear()
    labels = [k for k, v in summary.items() if is_sampler_label(k) and isinstance(v, dict)]
    for k, label in enumerate(labels):
        e = summary[label]
        per = e.get("per_spp") or []
        row = settings.rows.add()
        row.label = label
        row.color = charts.COLOR_NAMES[k % len(charts.COLOR_NAMES)]
        if e.get("slope") is not None:
            row.slope, (row.slope_lo, row.slope_hi) = e["slope"], e["slope_ci"]
        if per:
            row.rmse, row.seconds = per[-1]["rmse"], per[-1]["seconds"]
            eff = per[-1]["efficiency"]
            row.efficiency = eff if eff == eff and eff != float("inf") else 0.0
    images = []
    for key, use_seconds in (("spp", False), ("seconds", True)):
        canvas, _ = charts.summary_chart(summary, xcol="spp", use_seconds=use_seconds)
        write_png(os.path.join(outdir, f"chart_error_vs_{key}.png"), canvas)
        images.append(canvas_to_image(canvas, CHART_IMAGES[key]))
    run = summary.get("run", {})
    crops = _load_crops(os.path.join(outdir, "crops"), series_of_summary(summary), run.get("crop_spp"))
    if crops:
        canvas = charts.montage([c for _, c in crops])
        write_png(os.path.join(outdir, "chart_crops.png"), canvas)
        images.append(canvas_to_image(canvas, CHART_IMAGES["crops"]))
    if images:
        show(context, images[0])
    settings.result_dir = outdir
    return images


class SAMPLING_LAB_OT_compare_samplers(WorkerJobOperator, bpy.types.Operator):
    """Render the scene with each sampler at each spp and seed and compare error per sample and per second.
Esc stops after the current render and keeps the finished rows"""

    bl_idname = "sampling_lab.compare_samplers"
    bl_label = "Compare Samplers"
    bl_options = {"REGISTER"}

    _job = None
    _timer = None

    @classmethod
    def poll(cls, context):
        scene = context.scene
        if scene is None or scene.camera is None:
            cls.poll_message_set("The scene needs an active camera")
            return False
        if scene.name in ACTIVE_JOBS:
            cls.poll_message_set("A comparison is already running")
            return False
        return True

    def _start(self, context):
        from ...tracer.experiments.common.specs import parse_int_list, parse_sampler_specs
        from ...tracer.experiments.studies.study import small_scene
        from ..prepare import PrepareError, prepare_render
        from .compare_job import CompareJob
        scene = context.scene
        cs = scene.sampling_lab_compare
        cluster = cs.cluster.strip() or None
        try:
            specs = parse_sampler_specs(cs.samplers, flag=property_name(cs, "samplers"))
            spps = parse_int_list(cs.spp, flag=property_name(cs, "spp"))
            outlines = parse_int_list(cs.outline_samples, flag=property_name(cs, "outline_samples"))
            _check_mapping(specs, scene.sampling_lab)
            if cluster:
                from ...tracer.experiments.studies.cluster import check_cluster_args
                check_cluster_args(cluster, None)       # address and dask installed: one line, before export
            # The scene's sampler is not used (the list above is), its light paths, mapping and threads are.
            prepared = prepare_render(context.evaluated_depsgraph_get(), scene, sampler=False)
        except (ValueError, PrepareError) as exc:
            self.report({"ERROR"}, f"{PREFIX}{exc}")
            return None
        tscene = prepared.scene
        if cs.resolution:
            tscene = small_scene(tscene, cs.resolution)
        outdir = _output_dir(scene, cs)
        opts = {name: prepared.kwargs[name] for name in STUDY_RENDER_ARGUMENTS}
        opts.update(same_pattern=cs.same_pattern, scene_path=f"blend:{bpy.data.filepath}:{scene.name}",
                    outline_samples=outlines)
        self._outdir = outdir
        cs.status = (f"running {len(specs)} samplers x {len(spps)} spp x {cs.seeds} seeds"
                     + (f" on {cluster}" if cluster else ""))
        cs.running = True
        cs.progress = 0.0
        return CompareJob(tscene, specs, spps, cs.seeds, outdir, reference_spp=cs.reference_spp or None,
                          render_opts=opts, cluster=cluster).start()

    def _finish(self, context, job):
        cs = context.scene.sampling_lab_compare
        cs.running = False
        ACTIVE_JOBS.pop(context.scene.name, None)
        if job.error is not None:
            print(job.traceback)
            cs.status = f"failed: {job.error}"
            self.report({"ERROR"}, f"{PREFIX}Compare samplers failed: {job.error}")
            return {"CANCELLED"}
        summary = job.summary
        publish_results(context, context.scene, summary, self._outdir)
        run = summary["run"]
        state = "complete" if run["complete"] else "stopped"
        cs.status = f"{state}: {run['rows']} renders in {self._outdir}"
        cs.progress = 1.0 if run["complete"] else cs.progress
        self.report({"INFO"}, f"{PREFIX}comparison {state}, {run['rows']} renders -> {self._outdir}")
        return {"FINISHED"}

    def execute(self, context):
        job = self._start(context)
        if job is None:
            return {"CANCELLED"}
        ACTIVE_JOBS[context.scene.name] = job
        return self._launch(context, job, 0.2)

    def modal(self, context, event):
        job = self._job
        cs = context.scene.sampling_lab_compare
        if event.type == "ESC" and event.value == "PRESS":
            job.stop()
            cs.status = "stopping after the current render (finished rows are kept)"
            return {"RUNNING_MODAL"}                     # Esc is ours while the comparison runs
        if event.type != "TIMER" and job.running:
            return {"PASS_THROUGH"}
        done, total, text = job.progress()
        frac = done / max(total, 1)
        context.window_manager.progress_update(frac)
        cs.progress = frac
        context.workspace.status_text_set(f"Sampling Lab: compare samplers {done}/{total} · {text}"
                                          + (" · stopping" if job.stopped else " · Esc to stop"))
        for area in context.screen.areas if context.screen else ():
            if area.type == "IMAGE_EDITOR":
                area.tag_redraw()
        if job.running:
            return {"RUNNING_MODAL"}
        return self._end_modal(context)


class SAMPLING_LAB_OT_stop_compare(bpy.types.Operator):
    """Stop the running comparison after the current render (finished rows are kept)"""

    bl_idname = "sampling_lab.stop_compare"
    bl_label = "Stop Comparison"
    bl_options = {"REGISTER"}

    @classmethod
    def poll(cls, context):
        return context.scene is not None and context.scene.name in ACTIVE_JOBS

    def execute(self, context):
        ACTIVE_JOBS[context.scene.name].stop()
        context.scene.sampling_lab_compare.status = "stopping after the current render"
        self.report({"INFO"}, f"{PREFIX}the comparison stops after the current render (finished rows are kept)")
        return {"FINISHED"}


CLASSES = (SAMPLING_LAB_OT_draw_projection, SAMPLING_LAB_OT_compare_samplers, SAMPLING_LAB_OT_stop_compare)

_register_classes, _unregister_classes = bpy.utils.register_classes_factory(CLASSES)


def register():
    _register_classes()


def unregister():
    """Running comparisons stop after their current render (finished rows are kept), then the classes go."""
    for job in ACTIVE_JOBS.values():
        job.stop()
    ACTIVE_JOBS.clear()
    _unregister_classes()
