"""Blender half of the experiments: viewer panel/image, Compare samplers operator, register cycles."""
import csv
import json

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

import scene_builders as sb  # noqa: E402  (scripts/, put on sys.path by conftest)


def _mod(name):
    import importlib
    return importlib.import_module("sampling_lab." + name)


def test_register_unregister_repeatable(addon):
    exp = addon.addon.experiments
    exp.unregister()
    assert not hasattr(bpy.types.Scene, "sampling_lab_viewer")
    assert not hasattr(bpy.types, "SAMPLING_LAB_PT_viewer")
    exp.register()
    exp.unregister()
    exp.register()
    assert hasattr(bpy.types.Scene, "sampling_lab_viewer") and hasattr(bpy.types.Scene, "sampling_lab_compare")
    assert bpy.types.SAMPLING_LAB_PT_viewer.bl_space_type == "IMAGE_EDITOR"
    assert bpy.types.SAMPLING_LAB_PT_viewer.bl_category == "Sampling Lab"
    assert hasattr(bpy.ops.sampling_lab, "compare_samplers") and hasattr(bpy.ops.sampling_lab, "draw_projection")


def _pixels(img):
    buf = np.empty(img.size[0] * img.size[1] * 4, np.float32)
    img.pixels.foreach_get(buf)
    return buf.reshape(img.size[1], img.size[0], 4)[::-1]          # top-down


def test_viewer_draws_rasteriser_image_and_png(addon, empty_scene, tmp_path):
    proj = _mod("tracer.experiments.viewer.projection")
    raster = _mod("tracer.experiments.viewer.raster")
    v = empty_scene.sampling_lab_viewer
    v.auto_update = False
    v.sampler, v.randomize = "sobol", "owen"
    v.dim_x, v.dim_y, v.count, v.seed, v.size = 1, 3, 512, 5, 256
    v.png_path = str(tmp_path / "proj.png")
    assert bpy.ops.sampling_lab.draw_projection() == {"FINISHED"}
    img = bpy.data.images["Sampling Lab Projection"]
    assert tuple(img.size) == (256, 256)
    pts = addon.tracer.points("sobol", 512, 4, seed=5, randomize="owen")[:, [1, 3]]
    grid = proj.make_grid("sobol", (1, 3), 512, "auto")
    canvas, area = proj.draw_projection(pts, size=256, grid=grid)
    want = canvas.to_uint8()
    assert np.array_equal(raster.read_png(v.png_path), want)
    got = np.round(_pixels(img) * 255).astype(np.uint8)
    assert np.array_equal(got, want)
    from sampling_lab.addon.experiments.status import VIEWER_STATUS
    assert "0 cells off" in VIEWER_STATUS[empty_scene.name]          # Owen-scrambled Sobol is a (0,m,2)-net


def test_viewer_updates_on_property_change_and_reports_errors(addon, empty_scene):
    from sampling_lab.addon.experiments.status import VIEWER_STATUS
    v = empty_scene.sampling_lab_viewer
    v.auto_update = True
    v.sampler, v.randomize, v.count, v.size = "halton", "none", 64, 128
    img = bpy.data.images["Sampling Lab Projection"]
    first = _pixels(img).copy()
    v.count = 256
    assert not np.array_equal(_pixels(img), first)
    assert "n = 256" in VIEWER_STATUS[empty_scene.name]
    v.sampler = "random"             # random has no randomization 'none'? it has only 'none': valid
    v.randomize = "owen"             # invalid for random: reported, no exception
    assert VIEWER_STATUS[empty_scene.name].startswith("error:")
    assert bpy.ops.sampling_lab.draw_projection.poll()
    with pytest.raises(RuntimeError, match="Sampling Lab: error"):
        bpy.ops.sampling_lab.draw_projection()
    v.randomize = "none"
    v.pairs, v.pairs_upper, v.count = True, 3, 128
    img = bpy.data.images["Sampling Lab Projection"]
    assert img.size[0] == img.size[1] > 128


def _box_scene(scene):
    white = sb.new_material("white", "diffuse", (0.7, 0.7, 0.7))
    sb.add_box("room", (-1, -1, 0), (1, 1, 2), white, inward=True)
    sb.add_camera(location=(0, -0.95, 1.0), rotation=(np.pi / 2, 0, 0), lens=18)
    lamp = sb.new_material("lamp", "emission", (1, 1, 1), Strength=5.0)
    sb.add_quad("lamp", [(-0.3, -0.3, 1.99), (0.3, -0.3, 1.99), (0.3, 0.3, 1.99), (-0.3, 0.3, 1.99)], lamp)
    sb.set_resolution(32, 32)
    scene.sampling_lab.integrator = "path"


def test_compare_samplers_background(addon, empty_scene, tmp_path):
    _box_scene(empty_scene)
    cs = empty_scene.sampling_lab_compare
    cs.samplers, cs.spp, cs.seeds, cs.resolution, cs.reference_spp = "random,sobol:owen", "1,2,4", 2, 12, 64
    cs.output_dir = str(tmp_path / "cmp")
    assert bpy.ops.sampling_lab.compare_samplers() == {"FINISHED"}
    with open(tmp_path / "cmp" / "results.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 2 * 3 * 2
    js = json.loads((tmp_path / "cmp" / "summary.json").read_text())
    assert [r.label for r in cs.rows] == ["random:none", "sobol:owen"]
    for r in cs.rows:
        assert r.slope == pytest.approx(js[r.label]["slope"], rel=1e-6)
        assert r.rmse == pytest.approx(js[r.label]["per_spp"][-1]["rmse"], rel=1e-6)
    for name in ("Sampling Lab Error vs spp", "Sampling Lab Error vs seconds", "Sampling Lab Crops"):
        assert name in bpy.data.images
    assert (tmp_path / "cmp" / "chart_error_vs_spp.png").stat().st_size > 1000
    assert cs.status.startswith("complete")
    # the scene's render settings, the outline lattice off (the panel's own default 1, not the render
    # panel's 8), all recorded
    render = js["run"]["render"]
    assert empty_scene.sampling_lab.outline_samples == 8 and cs.outline_samples == "1"
    assert render["outline_samples"] == [1] and render["integrator"] == "path"
    assert render["rr_threshold"] == pytest.approx(empty_scene.sampling_lab.rr_threshold)
    assert {r["outline_samples"] for r in rows} == {"1"} and {r["integrator"] for r in rows} == {"path"}


def test_compare_samplers_outline_list_gives_a_curve_per_value(addon, empty_scene, tmp_path):
    _box_scene(empty_scene)
    cs = empty_scene.sampling_lab_compare
    cs.samplers, cs.spp, cs.seeds, cs.resolution, cs.reference_spp = "sobol:owen", "1,2", 1, 8, 16
    cs.outline_samples = "1,8"
    cs.output_dir = str(tmp_path / "cmp")
    assert bpy.ops.sampling_lab.compare_samplers() == {"FINISHED"}
    assert [r.label for r in cs.rows] == ["sobol:owen outline=1", "sobol:owen outline=8"]
    cs.outline_samples = "0"
    with pytest.raises(RuntimeError, match="Outline Samples: values must be >= 1, got 0"):
        bpy.ops.sampling_lab.compare_samplers()       # self.report ERROR: one line naming the property


def test_compare_job_stop_keeps_rows(addon, tmp_path):
    from sampling_lab.addon.experiments.compare_job import CompareJob
    tracer = addon.tracer
    st = _mod("tracer.experiments.studies.study")
    specs = _mod("tracer.experiments.common.specs").parse_sampler_specs("random")
    scene = st.small_scene(tracer.cornell_box(), 12)
    job = CompareJob(scene, specs, [1, 2, 4, 8], 2, str(tmp_path / "job"), reference_spp=64)
    seen = []
    real = job._on_progress

    def progress(done, total, text):
        real(done, total, text)
        if "spp=" in text:
            seen.append(done)
            if done >= 2:
                job.stop()

    job._on_progress = progress
    job.start().join(120)
    assert not job.running and job.error is None
    assert job.summary["run"]["complete"] is False
    with open(tmp_path / "job" / "results.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert 2 <= len(rows) < 8


class _Layout:
    """Records what a panel draws; prop() checks that the property exists."""

    def __init__(self, log):
        self.log = log
        self.use_property_split = self.use_property_decorate = self.active = False

    def _child(self, *a, **k):
        return _Layout(self.log)

    column = row = box = _child

    def prop(self, data, name, **k):
        assert name in data.bl_rna.properties, name
        self.log.append(("prop", name))

    def label(self, text="", **k):
        self.log.append(("label", text))

    def operator(self, idname, **k):
        mod, op = idname.split(".")
        assert hasattr(getattr(bpy.ops, mod), op), idname
        self.log.append(("operator", idname))

    def progress(self, **k):
        self.log.append(("progress", k.get("text")))


def test_panels_draw(addon, empty_scene):
    from types import SimpleNamespace
    from sampling_lab.addon.experiments import operators, panel
    ctx = SimpleNamespace(scene=empty_scene)
    for cls in (panel.SAMPLING_LAB_PT_viewer, panel.SAMPLING_LAB_PT_compare):
        log = []
        assert cls.poll(ctx)
        cls.draw(SimpleNamespace(layout=_Layout(log)), ctx)
        assert any(kind == "operator" for kind, _ in log)
    cs = empty_scene.sampling_lab_compare
    row = cs.rows.add()
    row.label, row.color, row.slope, row.slope_lo, row.slope_hi = "sobol:owen", "blue", -1.4, -1.5, -1.3
    operators.ACTIVE_JOBS[empty_scene.name] = object()
    try:
        log = []
        panel.SAMPLING_LAB_PT_compare.draw(SimpleNamespace(layout=_Layout(log)), ctx)
    finally:
        operators.ACTIVE_JOBS.clear()
    assert ("operator", "sampling_lab.stop_compare") in log
    assert ("label", "sobol:owen (blue)") in log and ("label", "-1.40 [-1.50,-1.30]") in log
    assert any(kind == "progress" for kind, _ in log)
    v = empty_scene.sampling_lab_viewer
    v.auto_update = False
    v.sampler, v.randomize = "random", "owen"
    log = []
    panel.SAMPLING_LAB_PT_viewer.draw(SimpleNamespace(layout=_Layout(log)), ctx)
    assert any(kind == "label" and "does not support owen" in text for kind, text in log)


def test_modal_esc_stops_and_finishes(addon, empty_scene):
    from types import SimpleNamespace
    from sampling_lab.addon.experiments.operators import SAMPLING_LAB_OT_compare_samplers as Op

    class Job:
        def __init__(self):
            self.stopped, self.running = False, True

        def stop(self):
            self.stopped = True

        def progress(self):
            return 3, 12, "sobol:owen spp=4 seed=1"

    status, progress, removed = [], [], []
    wm = SimpleNamespace(progress_update=progress.append, event_timer_remove=removed.append,
                         progress_end=lambda: None)
    ctx = SimpleNamespace(scene=empty_scene, window_manager=wm, screen=None,
                          workspace=SimpleNamespace(status_text_set=status.append))
    job = Job()
    me = SimpleNamespace(_job=job, _timer="T", _finish=lambda c, j: {"FINISHED"})
    me._end_modal = lambda c: Op._end_modal(me, c)      # the mix-in's shared end of a modal job
    assert Op.modal(me, ctx, SimpleNamespace(type="MOUSEMOVE", value="NOTHING")) == {"PASS_THROUGH"}
    assert Op.modal(me, ctx, SimpleNamespace(type="ESC", value="PRESS")) == {"RUNNING_MODAL"}
    assert job.stopped and "stopping" in empty_scene.sampling_lab_compare.status
    assert Op.modal(me, ctx, SimpleNamespace(type="TIMER", value="NOTHING")) == {"RUNNING_MODAL"}
    assert progress[-1] == pytest.approx(0.25) and "3/12" in status[-1] and "stopping" in status[-1]
    job.running = False
    assert Op.modal(me, ctx, SimpleNamespace(type="TIMER", value="NOTHING")) == {"FINISHED"}
    assert removed == ["T"] and status[-1] is None


def test_compare_samplers_scheduler_field_checked_before_export(addon, empty_scene, tmp_path):
    # The panel's Scheduler field goes to the study as its cluster; a bad address is refused in one line.
    from types import SimpleNamespace
    from sampling_lab.addon.experiments import panel
    _box_scene(empty_scene)
    cs = empty_scene.sampling_lab_compare
    log = []
    panel.SAMPLING_LAB_PT_compare.draw(SimpleNamespace(layout=_Layout(log)), SimpleNamespace(scene=empty_scene))
    assert ("prop", "cluster") in log
    cs.samplers, cs.spp, cs.seeds, cs.output_dir = "random", "1", 1, str(tmp_path / "cmp")
    cs.cluster = "nowhere:8786"
    with pytest.raises(RuntimeError, match="expected tcp://HOST:PORT of a Dask scheduler or local:N"):
        bpy.ops.sampling_lab.compare_samplers()
    assert not (tmp_path / "cmp").exists()
    cs.cluster = ""
