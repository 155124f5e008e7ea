"""The SAMPLING_LAB render engine, its settings, operators and the worker-thread job (real bpy)."""
from __future__ import annotations

import threading

import bpy
import numpy as np
import pytest
from pathlib import Path

import scene_builders as sb
from sampling_lab import tracer
from sampling_lab.addon import output, properties
from sampling_lab.addon.prepare import PrepareError, render_arguments
from sampling_lab.addon.export import export_depsgraph
from sampling_lab.addon.render_job import RenderJob, stats_line


def small_scene(scene, spp=4):
    """A lit diffuse box in front of the camera, 16x12 pixels."""
    sb.add_camera(location=(0, -5, 0.5))
    sb.set_resolution(16, 12)
    sb.add_box("Floor", (-3, -3, -1.1), (3, 3, -1.0), sb.new_material("Grey", color=(0.5, 0.5, 0.5)))
    sb.add_box("Block", (-0.5, -0.5, -1.0), (0.5, 0.5, 0.0), sb.new_material("Red", color=(0.8, 0.1, 0.1)))
    sb.add_light("Key", "AREA", 100.0, (0, -1, 3), size=1.0).visible_camera = True   # camera rays see its emission
    sb.set_world((0.2, 0.3, 0.4))
    s = scene.sampling_lab
    s.sampler, s.randomize, s.spp, s.seed, s.integrator = "random", "none", spp, 3, "path"
    return scene


def test_settings_enums_have_explicit_unique_ids(addon):
    for items in (properties.SAMPLERS, properties.RANDOMIZATIONS, properties.MAPPINGS, properties.INTEGRATORS):
        ids = [item[3] for item in items]
        assert len(set(ids)) == len(ids) and all(isinstance(i, int) for i in ids)
        assert all(item[2] and not item[2].endswith(".") for item in items)
    rna = bpy.types.Scene.bl_rna.properties["sampling_lab"].fixed_type.properties
    assert {"sampler", "randomize", "mapping", "spp", "seed", "integrator", "max_depth", "rr_start_depth",
            "threads"} <= set(rna.keys())
    assert [e.value for e in rna["sampler"].enum_items] == [i[3] for i in properties.SAMPLERS]


HISTORICAL_IDS = {"random": 0, "xorshift": 1, "mt19937": 2, "rand15": 3, "stratified": 4, "latin-hypercube": 5,
                  "halton": 6, "hammersley": 7, "sobol": 8, "lattice": 9, "cmj": 10, "pmj02": 11, "padded": 12,
                  "zsobol": 13}
R2 = Path(__file__).resolve().parents[2] / "docs" / "examples" / "r2_sampler.py"


def test_sampler_enum_is_the_tracer_catalogue_with_stable_ids(addon):
    rna = bpy.types.Scene.bl_rna.properties["sampling_lab"].fixed_type.properties
    ids = {e.identifier: e.value for e in rna["sampler"].enum_items}
    assert {k: ids[k] for k in HISTORICAL_IDS} == HISTORICAL_IDS       # what saved .blend files hold
    assert ids["plugin"] == 999
    assert set(ids) - {"plugin"} == {d["name"] for d in tracer.samplers() if not d["plugin"]}
    rids = {e.identifier: e.value for e in rna["randomize"].enum_items}
    assert {k: rids[k] for k in ("none", "cranley-patterson", "digit-shift", "permute-digits", "faure", "owen",
                                 "jitter", "owen-exact")} == {"none": 0, "cranley-patterson": 1, "digit-shift": 2,
                                                              "permute-digits": 3, "faure": 4, "owen": 5,
                                                              "jitter": 6, "owen-exact": 7}


def test_plugin_file_sampler_renders_with_f12(empty_scene, tmp_path, capfd):
    scene = small_scene(empty_scene, spp=4)
    s = scene.sampling_lab
    s.sampler = "plugin"
    with pytest.raises(PrepareError, match="Sampler Module: choose the Python file"):
        render_arguments(s)
    s.sampler_module = str(tmp_path / "nope.py")
    with pytest.raises(PrepareError, match="nope.py: no such file"):
        render_arguments(s)
    s.sampler_module = str(R2)
    s.randomize = "owen"
    with pytest.raises(PrepareError, match="Randomization: r2 does not support owen randomization; choose one of: "
                                           "cranley-patterson, none"):
        render_arguments(s)
    s.randomize = "none"
    kwargs = render_arguments(s)
    assert kwargs["sampler"] == "r2" and kwargs["sampler_module"] == str(R2)
    s.exr_path = str(tmp_path / "r2.exr")
    bpy.ops.render.render(write_still=False)
    img, header = tracer.read_exr(tmp_path / "r2.exr")
    assert header["sampler"] == "r2" and np.isfinite(img).all() and img.max() > 0
    direct = tracer.render(export_depsgraph(bpy.context.evaluated_depsgraph_get(), scene=scene).scene, **kwargs)
    assert np.array_equal(direct.image, img)                    # the plug-in's own points, deterministically


def test_switching_sampler_keeps_a_valid_randomization(empty_scene):
    s = empty_scene.sampling_lab
    s.sampler, s.randomize, s.mapping = "sobol", "owen", "global"
    s.sampler = "halton"            # owen and global are valid for halton: kept
    assert (s.randomize, s.mapping) == ("owen", "global")
    s.sampler = "padded"            # owen valid, global not: mapping falls back to per-pixel
    assert (s.randomize, s.mapping) == ("owen", "per-pixel")
    s.sampler = "random"            # owen invalid: the sampler's default
    assert s.randomize == "none"
    s.sampler = "padded"            # none invalid for padded: its default
    assert s.randomize == "owen"


def test_invalid_combination_is_explained(empty_scene):
    s = empty_scene.sampling_lab
    s.sampler, s.randomize = "random", "owen"
    with pytest.raises(PrepareError, match=r"^Randomization: random does not support owen randomization; "
                                           r"choose one of: none$"):
        render_arguments(s)
    s.randomize, s.rr_start_depth, s.max_depth = "none", 0, 0
    with pytest.raises(PrepareError, match=r"^Max Depth: Russian roulette is off \(Russian Roulette From = 0\) "
                                           r"and there is no bounce limit \(Max Depth = 0\)"):
        render_arguments(s)


def test_register_unregister_register(addon):
    addon.unregister()
    assert not hasattr(bpy.types.Scene, "sampling_lab")
    with pytest.raises(TypeError):
        bpy.context.scene.render.engine = "SAMPLING_LAB"
    addon.register()
    bpy.context.scene.render.engine = "SAMPLING_LAB"
    assert bpy.data.scenes.new("Fresh").sampling_lab.sampler == "sobol"     # defaults are back
    from bl_ui.properties_output import RENDER_PT_format
    from bl_ui.properties_data_camera import DATA_PT_lens
    assert "SAMPLING_LAB" in RENDER_PT_format.COMPAT_ENGINES and "SAMPLING_LAB" in DATA_PT_lens.COMPAT_ENGINES


def test_f12_renders_writes_exr_and_matches_the_tracer(empty_scene, tmp_path, capfd):
    scene = small_scene(empty_scene, spp=4)
    scene.sampling_lab.exr_path = str(tmp_path / "ours.exr")
    scene.render.image_settings.file_format = "OPEN_EXR"
    scene.render.image_settings.color_depth = "32"
    scene.render.filepath = str(tmp_path / "blender.exr")
    bpy.ops.render.render(write_still=True)
    ours, header = tracer.read_exr(tmp_path / "ours.exr")
    blenders, _ = tracer.read_exr(tmp_path / "blender.exr")
    assert ours.shape == (12, 16, 3) and np.isfinite(ours).all() and ours.max() > 0
    np.testing.assert_allclose(blenders[..., :3], ours, rtol=1e-6, atol=1e-7)    # Render Result = our image
    assert (header["sampler"], header["randomize"], int(header["spp"]), int(header["seed"])) == \
        ("random", "none", 4, 3)
    assert header["scene"] == "Scene" and "export_seconds" in header
    assert output.LAST_RENDERS["Scene"] == str(tmp_path / "ours.exr")
    # The same export rendered directly is bit-identical (deterministic, nothing lost in the hand-off).
    exported = export_depsgraph(bpy.context.evaluated_depsgraph_get(), scene=scene)
    direct = tracer.render(exported.scene, **render_arguments(scene.sampling_lab))
    assert np.array_equal(direct.image, ours)
    out = capfd.readouterr().out
    assert "Sampling Lab | pass 4/4 · random:none ·" in out and "M samples/s" in out
    assert "Sampling Lab | 4 spp in " in out and " s · random:none · " in out          # the last line


def test_errors_surface_as_render_errors(empty_scene):
    small_scene(empty_scene)
    empty_scene.sampling_lab.randomize = "owen"
    with pytest.raises(RuntimeError, match="Sampling Lab: Randomization: random does not support owen"):
        bpy.ops.render.render()
    empty_scene.sampling_lab.randomize = "none"
    bpy.data.objects.remove(bpy.data.objects["Camera"])
    empty_scene.camera = None
    with pytest.raises(RuntimeError, match="no camera"):
        bpy.ops.render.render()


def test_stats_line_format():
    assert stats_line(12, 64, "sobol", "owen", 1.34e6) == "pass 12/64 · sobol:owen · 1.3 M samples/s"


def test_render_job_cancel_keeps_whole_passes(empty_scene):
    scene = small_scene(empty_scene)
    sb.set_resolution(64, 48)
    exported = export_depsgraph(bpy.context.evaluated_depsgraph_get(), scene=scene)
    kwargs = dict(render_arguments(scene.sampling_lab), spp=1 << 16)
    job = RenderJob(exported.scene, kwargs).start()
    seen = threading.Event()
    while job.running:
        version, done, total, image, _ = job.progress()
        if done >= 2:
            seen.set()
            job.cancel()
        job.wait(0.01)
    assert seen.is_set() and job.error is None
    r = job.result
    assert r.cancelled and 2 <= r.spp < 1 << 16 and np.isfinite(r.image).all()
    full = tracer.render(exported.scene, **dict(kwargs, spp=r.spp))
    assert np.array_equal(full.image, r.image)        # the kept image is exactly the first r.spp samples


class _EscEngine:
    """Stands in for Blender's side of a RenderEngine during an interactive F12 (which a
    headless bpy cannot run): ``test_break`` turns true, as when the user presses Esc,
    once the stats line has shown ``break_after`` samples per pixel done."""
    from sampling_lab.addon.engine import SamplingLabRenderEngine as _Engine
    _stats = _Engine._stats
    _fail = _Engine._fail
    _render = _Engine._render

    def __init__(self, scene, break_after):
        self._scene = scene
        self.resolution_x = scene.render.resolution_x * scene.render.resolution_percentage // 100
        self.resolution_y = scene.render.resolution_y * scene.render.resolution_percentage // 100
        self.break_after = break_after
        self.stats, self.reports, self.shown, self.ended, self.breaks = [], [], [], None, 0

    def test_break(self):
        self.breaks += 1
        return any(line.startswith("pass ") and int(line[5:line.index("/")]) >= self.break_after
                   for line in self.stats)

    def update_stats(self, _a, text):
        self.stats.append(text)

    def report(self, kind, message):
        self.reports.append((next(iter(kind)), message))

    def error_set(self, message):
        self.reports.append(("ERROR_SET", message))

    def update_progress(self, _f):
        pass

    def frame_set(self, frame, subframe=0.0):
        # RenderEngine.frame_set: evaluates the scene at a (sub)frame, as the motion export asks
        self._scene.frame_set(frame, subframe=subframe)

    def begin_result(self, _x, _y, w, h):
        from types import SimpleNamespace
        self._rect = SimpleNamespace(foreach_set=lambda values: self.shown.append(np.array(values)))
        return SimpleNamespace(layers=[SimpleNamespace(passes={"Combined": SimpleNamespace(rect=self._rect)})])

    def update_result(self, _result):
        pass

    def end_result(self, result, cancel=False):
        self.ended = cancel


def test_esc_during_f12_cancels_and_keeps_the_samples_done(empty_scene, tmp_path):
    scene = small_scene(empty_scene, spp=1 << 16)
    sb.set_resolution(64, 48)
    scene.sampling_lab.exr_path = str(tmp_path / "esc.exr")
    fake = _EscEngine(scene, break_after=2)
    fake._render(bpy.context.evaluated_depsgraph_get())
    assert ("ERROR_SET" not in [k for k, _ in fake.reports]), fake.reports
    assert fake.ended is False                              # the result is kept, not discarded
    assert "cancelling (keeping the samples done so far)" in fake.stats
    assert fake.stats[-1].startswith("cancelled: kept ")
    image, header = tracer.read_exr(tmp_path / "esc.exr")
    spp = int(header["spp"])
    assert 2 <= spp < 1 << 16                                # stopped early, whole passes kept
    # The picture shown and written is exactly the first `spp` samples, rendered directly.
    exported = export_depsgraph(bpy.context.evaluated_depsgraph_get(), scene=scene)
    direct = tracer.render(exported.scene, **dict(render_arguments(scene.sampling_lab), spp=spp))
    np.testing.assert_array_equal(image, direct.image)
    final = fake.shown[-1].reshape(48, 64, 4)
    np.testing.assert_array_equal(final[..., 3], 1.0)
    np.testing.assert_allclose(final[::-1, :, :3], direct.image, rtol=1e-6)     # passes are stored bottom-up


def test_export_operator_writes_a_scene_the_cli_reads(empty_scene, tmp_path):
    scene = small_scene(empty_scene)
    path = tmp_path / "scene.json"
    assert bpy.ops.sampling_lab.export_scene(filepath=str(path)) == {"FINISHED"}
    loaded = tracer.load_scene(path)
    exported = export_depsgraph(bpy.context.evaluated_depsgraph_get(), scene=scene).scene
    assert loaded.render["sampler"] == "random" and loaded.render["spp"] == 4
    kwargs = render_arguments(scene.sampling_lab)
    assert np.array_equal(tracer.render(loaded, **kwargs).image, tracer.render(exported, **kwargs).image)


def test_render_with_sampler_operator_loads_the_image(empty_scene, tmp_path):
    scene = small_scene(empty_scene, spp=2)
    scene.sampling_lab.exr_path = str(tmp_path / "op.exr")
    assert bpy.ops.sampling_lab.render_with_sampler() == {"FINISHED"}
    image = bpy.data.images[output.IMAGE_NAME]
    assert image.colorspace_settings.name == "Linear Rec.709" and tuple(image.size) == (16, 12)
    pixels = np.empty(16 * 12 * 4, dtype=np.float32)
    image.pixels.foreach_get(pixels)
    exr, _ = tracer.read_exr(tmp_path / "op.exr")
    np.testing.assert_allclose(pixels.reshape(12, 16, 4)[::-1, :, :3], exr, rtol=1e-6)
    assert bpy.ops.sampling_lab.open_last_render() == {"FINISHED"}


def test_scene_check_lists_problems_before_rendering(empty_scene):
    from sampling_lab.addon import scene_check
    small_scene(empty_scene)
    tex = sb.new_material("Toon")
    nt = tex.node_tree
    nt.nodes.clear()
    nt.links.new(nt.nodes.new("ShaderNodeBsdfToon").outputs[0],
                 nt.nodes.new("ShaderNodeOutputMaterial").inputs["Surface"])
    bpy.data.objects["Block"].data.materials[0] = tex
    assert bpy.ops.sampling_lab.check_scene() == {"FINISHED"}
    assert scene_check.scene_warnings("Scene") == [
        "material 'Toon': node 'Toon BSDF' (Toon BSDF) is not supported: replaced by a grey diffuse (albedo 0.8)"]
    bpy.data.objects.remove(bpy.data.objects["Camera"])
    bpy.ops.sampling_lab.check_scene()
    assert scene_check.scene_warnings("Scene") == ["error: scene 'Scene' has no active camera (Scene Properties > Camera)"]


@pytest.mark.parametrize("kind,settings,unhittable", [
    ("POINT", {"shadow_soft_size": 0.0}, True), ("POINT", {"shadow_soft_size": 0.1}, False),
    ("SPOT", {"shadow_soft_size": 0.0}, True), ("SPOT", {"shadow_soft_size": 0.1}, False),
    ("SUN", {"angle": 0.0}, True), ("SUN", {"angle": 0.01}, False), ("AREA", {"size": 0.5}, False)])
def test_path_integrator_hint_names_exactly_the_lights_it_cannot_hit(empty_scene, kind, settings, unhittable):
    # The panel's hint must agree with what the tracer itself reports for the exported scene.
    from sampling_lab.addon.hints import unhittable_light
    sb.add_camera(location=(0, -5, 0.5))
    sb.set_resolution(4, 3)
    sb.add_box("Floor", (-3, -3, -1.1), (3, 3, -1.0), sb.new_material("Grey", color=(0.5, 0.5, 0.5)))
    light = sb.add_light("L", kind, 10.0, (0, -1, 3), **settings)
    assert unhittable_light(light) is unhittable
    exported = export_depsgraph(bpy.context.evaluated_depsgraph_get(), scene=empty_scene)
    res = tracer.render(exported.scene, sampler="random", spp=1, integrator="path", max_depth=2)
    assert any("cannot hit" in w for w in res.warnings) is unhittable, res.warnings


def test_f12_reports_what_the_render_found_a_lamp_inside_glass(empty_scene, tmp_path):
    """A point light of radius 0 inside a glass ball: F12 renders a black floor and says why
    (issue 32, item 14), as tracer.render's warnings do, instead of a silent black image."""
    sb.add_camera(location=(0, -4, 1.5), rotation=(1.2, 0, 0))
    sb.set_resolution(16, 12)
    sb.add_quad("Floor", [(-3, -3, 0), (3, -3, 0), (3, 3, 0), (-3, 3, 0)], sb.new_material("Grey"))
    glass = sb.new_material("Glass", "glass", (1, 1, 1), IOR=1.5)
    bpy.ops.mesh.primitive_uv_sphere_add(radius=0.5, location=(0, 0, 1), segments=24, ring_count=12)
    bpy.context.active_object.data.materials.append(glass)
    sb.add_light("Bulb", "POINT", 50.0, (0, 0, 1)).data.shadow_soft_size = 0.0
    sb.set_world((0.0, 0.0, 0.0), 0.0)
    s = empty_scene.sampling_lab
    s.sampler, s.randomize, s.spp, s.seed, s.integrator = "random", "none", 4, 3, "nee"
    s.exr_path = str(tmp_path / "bulb.exr")
    fake = _EscEngine(empty_scene, break_after=1 << 30)
    fake._render(bpy.context.evaluated_depsgraph_get())
    warnings = [m for k, m in fake.reports if k == "WARNING" and "caustic" in m]
    assert len(warnings) == 1 and "'Bulb'" in warnings[0], fake.reports
    image, _ = tracer.read_exr(tmp_path / "bulb.exr")
    assert float(np.abs(image[..., :3]).max()) == 0.0
