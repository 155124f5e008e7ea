"""One preparation for every render (addon/prepare.py): the engine, the operators and the
viewport pass the tracer the same arguments, and a bad setting stops each of them with one
line naming the property."""
from __future__ import annotations

from types import SimpleNamespace

import bpy
import numba
import pytest

import scene_builders as sb
from sampling_lab import tracer
from sampling_lab.addon import viewport
from sampling_lab.addon.prepare import PrepareError, prepare_render

# The settings of the scene and, written down from them by hand, what tracer.render must get:
# Max Depth 0 = no limit (None); Threads 0 = the preference's Default Threads (0 there: None, all cores).
CASES = {
    "explicit": ({"sampler": "halton", "randomize": "owen", "mapping": "global", "spp": 3, "seed": 5,
                  "integrator": "path", "max_depth": 4, "rr_start_depth": 2, "rr_threshold": 0.25,
                  "outline_samples": 3, "threads": 1},
                 {"sampler": "halton", "randomize": "owen", "mapping": "global", "spp": 3, "seed": 5,
                  "integrator": "path", "max_depth": 4, "rr_start_depth": 2, "rr_threshold": 0.25,
                  "outline_samples": 3, "threads": 1}),
    "zeros": ({"sampler": "sobol", "randomize": "digit-shift", "mapping": "per-pixel", "spp": 2, "seed": 0,
               "integrator": "nee", "max_depth": 0, "rr_start_depth": 1, "rr_threshold": 1.0,
               "outline_samples": 1, "threads": 0},
              {"sampler": "sobol", "randomize": "digit-shift", "mapping": "per-pixel", "spp": 2, "seed": 0,
               "integrator": "nee", "max_depth": None, "rr_start_depth": 1, "rr_threshold": 1.0,
               "outline_samples": 1, "threads": None}),
    # the sampler's own options (Sampler Options, parsed like a label's {...}) go as sampler_options
    "options": ({"sampler": "oa-bush", "randomize": "jitter", "sampler_options": "strength=3", "mapping": "per-pixel",
                 "spp": 27, "seed": 1, "integrator": "nee", "max_depth": 3, "rr_start_depth": 1, "rr_threshold": 0.5,
                 "outline_samples": 1, "threads": 1},
                {"sampler": "oa-bush", "randomize": "jitter", "sampler_options": {"strength": 3},
                 "mapping": "per-pixel", "spp": 27, "seed": 1, "integrator": "nee", "max_depth": 3,
                 "rr_start_depth": 1, "rr_threshold": 0.5, "outline_samples": 1, "threads": 1}),
}
ARGUMENTS = tuple(CASES["explicit"][1]) + ("sampler_options",)


def _scene(scene, tmp_path, settings):
    sb.add_camera(location=(0, -5, 0.5))
    sb.set_resolution(8, 6)
    sb.add_box("Floor", (-3, -3, -1.1), (3, 3, -1.0), sb.new_material("Grey", color=(0.5, 0.5, 0.5)))
    sb.add_light("Key", "AREA", 100.0, (0, -1, 3), size=1.0)
    s = scene.sampling_lab
    s.sampler = settings["sampler"]                     # first: switching the sampler may reset the others
    for name, value in settings.items():
        setattr(s, name, value)
    s.exr_path = str(tmp_path / "out.exr")
    scene.sampling_lab_forensics.replicates = 0
    return scene


@pytest.fixture
def renders(monkeypatch):
    """The keyword arguments of every tracer.render call (the renders still run)."""
    calls, real = [], tracer.render

    def recorder(scene, **kwargs):
        calls.append(kwargs)
        return real(scene, **kwargs)
    monkeypatch.setattr(tracer, "render", recorder)
    return calls


def _used(kwargs):
    return {name: kwargs[name] for name in ARGUMENTS if name in kwargs}


class _ViewEngine:
    from sampling_lab.addon.engine import SamplingLabRenderEngine as _Engine
    view_update = _Engine.view_update

    def update_stats(self, _a, _text):
        pass


def _view_context(scene):
    dg = bpy.context.evaluated_depsgraph_get()
    cam = scene.camera
    window = cam.calc_matrix_camera(dg, x=8, y=6, scale_x=1.0, scale_y=1.0)
    return SimpleNamespace(scene=scene, region=SimpleNamespace(width=8, height=6),
                           region_data=SimpleNamespace(view_matrix=cam.matrix_world.inverted(),
                                                       window_matrix=window, view_perspective="CAMERA"))


@pytest.mark.parametrize("case", sorted(CASES))
def test_engine_operators_and_viewport_give_the_tracer_the_settings(empty_scene, tmp_path, renders, monkeypatch,
                                                                    case):
    settings, expected = CASES[case]
    scene = _scene(empty_scene, tmp_path, settings)
    bpy.ops.render.render()                                               # F12 / blender -b -f
    assert [_used(k) for k in renders] == [expected]
    renders.clear()
    assert bpy.ops.sampling_lab.render_with_sampler() == {"FINISHED"}
    assert [_used(k) for k in renders] == [expected]
    renders.clear()
    assert bpy.ops.sampling_lab.pixel_forensics() == {"FINISHED"}        # replicates 0: one render
    assert [_used(k) for k in renders] == [expected]
    # Export Scene stores them for `python -m tracer render` (threads too, which the CLI takes from its flag).
    assert bpy.ops.sampling_lab.export_scene(filepath=str(tmp_path / "s.json")) == {"FINISHED"}
    assert tracer.load_scene(tmp_path / "s.json").render == expected
    # The Rendered viewport hands each of its renders the arguments view_update resolved.
    engine = _ViewEngine()
    try:
        viewport.view_update(engine, _view_context(scene), bpy.context.evaluated_depsgraph_get())
        assert viewport.session_of(engine).kwargs == expected
    finally:
        viewport.free(engine)
    # Compare Samplers takes the light paths, mapping and threads (its own list gives the samplers).
    from sampling_lab.addon.experiments import compare_job, operators
    started = {}

    class Job:
        def __init__(self, scene, specs, spps, seeds, outdir, **kw):
            started.update(kw["render_opts"])

        def start(self):
            return self
    monkeypatch.setattr(compare_job, "CompareJob", Job)
    cs = scene.sampling_lab_compare
    cs.samplers, cs.spp, cs.output_dir = "halton:none,sobol:owen", "1,2", str(tmp_path / "cmp")
    me = SimpleNamespace(report=lambda kind, text: pytest.fail(text))
    assert operators.SAMPLING_LAB_OT_compare_samplers._start(me, bpy.context) is not None
    assert {k: started[k] for k in operators.STUDY_RENDER_ARGUMENTS} == \
        {k: expected[k] for k in ("integrator", "max_depth", "rr_start_depth", "rr_threshold", "mapping", "threads")}


def _sampling_lab_lines(exc):
    return [line for line in str(exc).splitlines() if "Sampling Lab" in line]


BAD = {
    "randomize": ({"sampler": "random", "randomize": "owen"},
                  "Randomization: random does not support owen randomization; choose one of: none"),
    "mapping": ({"sampler": "padded", "randomize": "owen", "mapping": "global"},
                "Mapping: padded does not support the global mapping; choose one of: per-pixel"),
    "max_depth": ({"sampler": "random", "randomize": "none", "rr_start_depth": 0, "max_depth": 0},
                  "Max Depth: Russian roulette is off (Russian Roulette From = 0) and there is no bounce limit "
                  "(Max Depth = 0): paths would never end; set Max Depth or turn Russian roulette on"),
    "sampler_options": ({"sampler": "oa-bush", "randomize": "jitter", "sampler_options": "strenght=3"},
                        "Sampler Options: oa-bush has no option 'strenght'; valid: strength"),
    "sampler_options_syntax": ({"sampler": "halton", "randomize": "owen", "sampler_options": "base"},
                               "Sampler Options: sampler options 'base': expected key=value, got 'base'"),
    "threads": ({"sampler": "random", "randomize": "none", "threads": 1024},
                f"Threads: 1024 is more than the {numba.config.NUMBA_NUM_THREADS} threads the tracer runs on "
                "this computer; set 0 for all of them"),
}


@pytest.mark.parametrize("bad", sorted(BAD))
def test_a_bad_setting_stops_every_path_with_one_line_naming_it(empty_scene, tmp_path, renders, bad):
    settings, message = BAD[bad]
    scene = _scene(empty_scene, tmp_path, settings)
    with pytest.raises(PrepareError) as info:
        prepare_render(bpy.context.evaluated_depsgraph_get(), scene)
    assert str(info.value) == message
    calls = [bpy.ops.render.render, bpy.ops.sampling_lab.render_with_sampler, bpy.ops.sampling_lab.pixel_forensics]
    if bad != "threads":                  # an export needs no kernels: the thread count is not checked
        calls.append(lambda: bpy.ops.sampling_lab.export_scene(filepath=str(tmp_path / "s.json")))
    for call in calls:
        with pytest.raises(RuntimeError) as info:
            call()
        lines = _sampling_lab_lines(info.value)
        assert len(lines) == 1 and lines[0].endswith(f"Sampling Lab: {message}"), (call, str(info.value))
    assert renders == [] and not (tmp_path / "out.exr").exists() and not (tmp_path / "s.json").exists()


def test_compare_samplers_checks_its_samplers_against_the_scene_mapping(empty_scene, tmp_path, renders):
    scene = _scene(empty_scene, tmp_path, {"sampler": "sobol", "randomize": "owen", "mapping": "global"})
    cs = scene.sampling_lab_compare
    cs.samplers, cs.spp, cs.output_dir = "halton:none,padded:owen", "1", str(tmp_path / "cmp")
    with pytest.raises(RuntimeError) as info:
        bpy.ops.sampling_lab.compare_samplers()
    assert _sampling_lab_lines(info.value)[0].endswith(
        "Sampling Lab: Mapping: padded does not support the global mapping; choose one of: per-pixel")
    assert renders == [] and not (tmp_path / "cmp").exists()


def test_an_export_problem_is_one_line_too(empty_scene, tmp_path):
    scene = _scene(empty_scene, tmp_path, {"sampler": "random", "randomize": "none"})
    bpy.data.objects.remove(bpy.data.objects["Camera"])
    scene.camera = None
    with pytest.raises(RuntimeError) as info:
        bpy.ops.sampling_lab.export_scene(filepath=str(tmp_path / "s.json"))
    lines = _sampling_lab_lines(info.value)
    assert len(lines) == 1 and lines[0].endswith(
        "Sampling Lab: scene 'Scene' has no active camera (Scene Properties > Camera)")
